# The two Quickstart commands. Each runs tools/setup.sh first (idempotent: Chromium
# if root can install it, .venv, the package), so both work on a fresh machine.
VENV := .venv
OUT := out

.PHONY: setup demo test bench

setup:
	@bash tools/setup.sh

# The sample intersection: solve with the default method (local-search),
# render every camera's view, the coverage map and a top-down overview, and cut
# each camera's solved view from its panorama.
demo: setup
	$(VENV)/bin/ptz3d scene check assets/intersection.toml
	$(VENV)/bin/ptz3d solve assets/intersection.toml -o $(OUT)/intersection
	$(VENV)/bin/ptz3d render $(OUT)/intersection/scene.toml -o $(OUT)/intersection/views
	$(VENV)/bin/ptz3d plot $(OUT)/intersection/scene.toml --layer overview -o $(OUT)/intersection/overview.png
	$(VENV)/bin/ptz3d views $(OUT)/intersection/scene.toml -o $(OUT)/intersection/pano_views
	@echo "outputs in $(OUT)/intersection/: result.json, scene.toml (the solved cameras), map.png, overview.png,"
	@echo "  views/<camera>.png (rendered), pano_views/<camera>.png (cut from each camera's panorama)"

test: setup
	$(VENV)/bin/python -m pytest -q

bench: setup
	$(VENV)/bin/ptz3d bench
