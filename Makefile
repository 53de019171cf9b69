# Two commands for a newcomer: `make demo` and `make test`. Both create .venv when missing.
PYTHON ?= $(shell command -v python3.11 || command -v python3)
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.tan_gis-installed

.PHONY: demo test bench lint clean
.PHONY: test-qgis plugin-zip

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

$(STAMP): pyproject.toml constraints.txt | $(BIN)/python
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev]'
	touch $@

demo: $(STAMP)
	$(BIN)/tan demo

test: $(STAMP)
	$(BIN)/python -m pytest
	@$(MAKE) --no-print-directory test-qgis-if-available

bench: $(STAMP)
	$(BIN)/python benchmarks/run.py

lint: $(STAMP)
	$(BIN)/ruff check tan_gis tests benchmarks examples qgis_plugin docs
	$(BIN)/mypy

clean:
	rm -rf $(VENV) tan_demo_output .pytest_cache .mypy_cache .ruff_cache

# QGIS provider tests: the system Python has PyQGIS (Debian: apt-get install qgis python3-qgis
# qgis-providers python3-pytest); `tan` comes from $(VENV) as a separate process. `make test` runs
# them after the venv suite when QGIS is installed, and says so when it is not.
QGIS_PYTHON ?= /usr/bin/python3
test-qgis: $(STAMP)
	QT_QPA_PLATFORM=offscreen TAN_EXECUTABLE=$(abspath $(BIN))/tan $(QGIS_PYTHON) -m pytest -c tests/qgis/pytest.ini tests/qgis

.PHONY: test-qgis-if-available
test-qgis-if-available:
	@if $(QGIS_PYTHON) -c "import qgis.core, pytest" 2>/dev/null; then $(MAKE) --no-print-directory test-qgis; \
	else echo "QGIS tests skipped: $(QGIS_PYTHON) cannot import qgis.core and pytest (apt-get install qgis python3-qgis qgis-providers python3-pytest)"; fi

# A zip for QGIS's Plugins → Manage and Install Plugins → Install from ZIP.
PLUGIN_ZIP ?= dist/tan_gis_processing.zip
plugin-zip:
	$(PYTHON) qgis_plugin/tools/make_zip.py $(PLUGIN_ZIP)
