# dynogen: quick start is `make demo` and `make test` on a fresh machine.
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
DEB_PACKAGES := gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm cppcheck clang frama-c-base
OUT ?= out

.PHONY: setup system-deps python-deps demo test bench prove clean

setup: system-deps python-deps

# Debian packages: the cross toolchain, QEMU, cppcheck, clang and Frama-C (Eva, for `make prove`); installed when missing.
system-deps:
	@missing=""; for p in $(DEB_PACKAGES); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	fi

python-deps: $(STAMP)

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q --disable-pip-version-check --upgrade pip
	$(PY) -m pip install -q --disable-pip-version-check -e '.[test,tools,campaign]'
	touch $@

# The main job on the shipped bench configuration: generate the C, prove it equal to the
# Python reference (quick vector set, closed-loop windows), run the DLC scenario.
demo: setup
	$(PY) -m dynogen codegen --out $(OUT)/demo/c
	$(PY) -m dynogen verify --quick --c-dir $(OUT)/demo/c --out $(OUT)/demo/verify
	$(PY) -m dynogen simulate --scenario dlc --controller snpi-rbf --out $(OUT)/demo/dlc
	@echo "verification report: $(OUT)/demo/verify/report.md"
	@echo "DLC figures: $(OUT)/demo/dlc/"

test: setup
	$(PY) -m pytest -q -n 2 --dist loadfile

bench: setup
	$(PY) benchmarks/run.py

# Proof of no run-time error: Frama-C Eva over every generated step, both precisions
# (report in $(OUT)/prove/prove.md; exit 1 on an undefined-behaviour alarm or an unargued NaN alarm).
prove: setup
	$(PY) -m dynogen prove --out $(OUT)/prove

clean:
	rm -rf $(OUT) build .pytest_cache
