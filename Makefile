# The two Quickstart commands. Each runs tools/setup.sh first (idempotent:
# libusb, .venv, the package), so both work on a fresh machine.
VENV := .venv
OUT := out

.PHONY: setup demo test bench

setup:
	@bash tools/setup.sh

demo: setup
	$(VENV)/bin/ptz3d scene check assets/sample_plaza.toml
	$(VENV)/bin/ptz3d evaluate assets/sample_plaza.toml
	$(VENV)/bin/ptz3d solve assets/sample_plaza.toml --method pq-vpf -o $(OUT)/sample_plaza
	$(VENV)/bin/ptz3d plot $(OUT)/sample_plaza/scene.toml --layer quality -o $(OUT)/sample_plaza/quality.png
	@echo "outputs in $(OUT)/sample_plaza/: result.json, scene.toml (the solved cameras), map.png, quality.png"

test: setup
	$(VENV)/bin/python -m pytest -q

bench: setup
	$(VENV)/bin/ptz3d bench
