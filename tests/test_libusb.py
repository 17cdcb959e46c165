"""``import open3d`` works without the system libusb: ptz3d.raycast loads the libusb-package wheel's copy first.

The hiding test runs Python in a private mount namespace (``unshare --mount``,
root only) with ``/dev/null`` bind-mounted over every system copy of
``libusb-1.0.so.0``, so the dynamic loader cannot use it; elsewhere it skips and
says why.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap

import pytest

from ptz3d import raycast

linux_only = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="ptz3d preloads libusb on Linux only")

# Run in the child: a box's raycasting scene, one ray down onto its top face (z = 0.5), and what was preloaded.
CHILD = textwrap.dedent("""
    import ctypes, numpy as np, trimesh
    try:
        ctypes.CDLL("libusb-1.0.so.0")
        raise SystemExit("the system libusb is still visible")
    except OSError:
        pass
    from ptz3d import raycast
    scene = raycast.raycasting_scene(trimesh.creation.box())
    t = raycast.first_hits(scene, np.array([0.0, 0.0, 5.0]), np.array([[0.0, 0.0, -1.0]]))
    assert abs(float(t[0]) - 4.5) < 1e-5, t
    print("preloaded:", raycast._preload_libusb())
""")


def system_libusb_files() -> list[str]:
    """Real paths of the system's ``libusb-1.0.so.0`` copies, from the loader cache (``ldconfig -p``)."""
    ldconfig = shutil.which("ldconfig") or "/sbin/ldconfig"
    try:
        listing = subprocess.run([ldconfig, "-p"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return []
    paths = {os.path.realpath(line.split("=>")[-1].strip())
             for line in listing.splitlines() if line.strip().startswith(raycast.LIBUSB_SONAME)}
    return sorted(p for p in paths if os.path.isfile(p))


def hiding_unavailable() -> str | None:
    """Why the system libusb cannot be hidden here, or None when it can."""
    if not sys.platform.startswith("linux"):
        return "the system libusb is hidden with a Linux mount namespace"
    if os.geteuid() != 0:
        return "hiding the system libusb needs root (unshare --mount and a bind mount)"
    if shutil.which("unshare") is None:
        return "util-linux's unshare is not installed"
    probe = subprocess.run(["unshare", "--mount", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        return f"unshare --mount is not allowed here: {probe.stderr.strip()}"
    return None


def run_without_system_libusb(code: str) -> subprocess.CompletedProcess:
    """Run ``code`` in a fresh Python whose dynamic loader cannot use the system libusb (or skip, saying why)."""
    reason = hiding_unavailable()
    if reason:
        pytest.skip(reason)
    mounts = " && ".join(f"mount --bind /dev/null '{path}'" for path in system_libusb_files()) or "true"
    script = f'{mounts} && exec "$0" -c "$1"'
    return subprocess.run(["unshare", "--mount", "sh", "-c", script, sys.executable, code],
                          capture_output=True, text=True, timeout=120)


@linux_only
def test_import_works_with_the_system_libusb_hidden():
    pytest.importorskip("libusb_package", reason="the libusb-package wheel is not installed")
    proc = run_without_system_libusb(CHILD)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "preloaded: " in proc.stdout and "libusb_package" in proc.stdout, proc.stdout


@linux_only
def test_neither_library_is_one_line_with_the_fix():
    """No system libusb and no wheel: the open3d import fails with one line that says what to install."""
    code = textwrap.dedent("""
        import sys, trimesh
        sys.modules["libusb_package"] = None  # as if the wheel were not installed
        from ptz3d import raycast
        try:
            raycast.raycasting_scene(trimesh.creation.box())
        except ImportError as err:
            print("ERROR", err)
    """)
    proc = run_without_system_libusb(code)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = [line for line in proc.stdout.splitlines() if line.startswith("ERROR")]
    assert len(lines) == 1 and "pip install libusb-package" in lines[0], proc.stdout
    assert "libusb-1.0.so.0" in lines[0]


@linux_only
def test_preload_is_a_no_op_when_the_system_library_loads():
    """With the system library present, nothing is loaded from the wheel (run in a fresh process)."""
    if not system_libusb_files():
        pytest.skip("this machine has no system libusb-1.0.so.0")
    code = ("import sys; from ptz3d import raycast; print(raycast._preload_libusb()); "
            "print('libusb_package' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["system", "False"]


@linux_only
def test_preload_runs_once_per_process():
    assert raycast._preload_libusb() is raycast._preload_libusb()


def test_preload_does_nothing_off_linux(monkeypatch):
    monkeypatch.setattr(raycast.sys, "platform", "darwin")
    assert raycast._preload_libusb.__wrapped__() is None
