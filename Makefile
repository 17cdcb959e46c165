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
	$(VENV)/bin/ptz3d plot assets/sample_plaza.toml -o $(OUT)/sample_plaza_coverage.png
	$(VENV)/bin/ptz3d plot assets/sample_plaza.toml --layer quality -o $(OUT)/sample_plaza_quality.png
	@echo "outputs in $(OUT)/"

test: setup
	$(VENV)/bin/python -m pytest -q

bench: setup
	$(VENV)/bin/ptz3d bench
