# make demo : set everything up, render every sample scene in every style into out/
# make test : set everything up, run the whole test suite (both supported Blenders)
# make install : put toon-core on PATH (a link in $(BINDIR) to the venv's command)
.PHONY: demo test venv venv45 bench clean print-pythons install

# Blender 5.2 LTS needs Python 3.13; Blender 4.5 LTS needs Python 3.11.
# The first candidate that really runs that version (a pyenv shim may exist but fail).
find_python = $(firstword $(foreach p,$(1) $(wildcard $(HOME)/.pyenv/versions/$(2)*/bin/$(1)),$(shell $(p) -c 'import sys; sys.exit(sys.version_info[:2] != ($(subst .,$(comma),$(2))))' >/dev/null 2>&1 && echo $(p))))
comma := ,
PYTHON313 ?= $(call find_python,python3.13,3.13)
PYTHON311 ?= $(call find_python,python3.11,3.11)
BPY_5 ?= bpy==5.2.3
BPY_4 ?= bpy==4.5.*

VENV := .venv
VENV45 := .venv-blender45

venv: $(VENV)/.installed
venv45: $(VENV45)/.installed

$(VENV)/.installed: pyproject.toml
	@test -n "$(PYTHON313)" || { echo "Python 3.13 is needed for Blender 5.2 (bpy). Install it (e.g. 'pyenv install 3.13') or set PYTHON313=/path/to/python3.13"; exit 2; }
	$(PYTHON313) -m venv $(VENV)
	$(VENV)/bin/python -m pip install -q --upgrade pip
	$(VENV)/bin/python -m pip install -q "$(BPY_5)" -e ".[test,farm]"
	touch $@

$(VENV45)/.installed: pyproject.toml
	@test -n "$(PYTHON311)" || { echo "Python 3.11 is needed for Blender 4.5 (bpy). Install it or set PYTHON311=/path/to/python3.11"; exit 2; }
	$(PYTHON311) -m venv $(VENV45)
	$(VENV45)/bin/python -m pip install -q --upgrade pip
	$(VENV45)/bin/python -m pip install -q "$(BPY_4)" "numpy<2" -e ".[test,farm]"
	touch $@

demo: venv
	$(VENV)/bin/python scripts/demo.py

test: venv venv45
	$(VENV)/bin/python -m pytest -q tests
	$(VENV45)/bin/python -m pytest -q tests/blender

BINDIR ?= $(HOME)/.local/bin
install: venv
	mkdir -p "$(BINDIR)"
	ln -sf "$(abspath $(VENV))/bin/toon-core" "$(BINDIR)/toon-core"
	@echo "toon-core -> $(BINDIR)/toon-core (put $(BINDIR) on PATH if it is not; or: . $(VENV)/bin/activate)"

bench: venv
	$(VENV)/bin/python scripts/bench_core.py
	$(VENV)/bin/python scripts/bench_startup.py
	$(VENV)/bin/python scripts/bench_batch.py

clean:
	rm -rf $(VENV) $(VENV45) out dist build *.egg-info

print-pythons:
	@echo "PYTHON313=$(PYTHON313)"; echo "PYTHON311=$(PYTHON311)"
