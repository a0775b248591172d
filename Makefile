# The two commands of the README: `make demo` (main job) and `make test` (every test).
# Both install what they need: the Python venv in .venv (pip's cache lives outside the clone)
# and the release build of the workspace.

PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
CARGO   ?= cargo
OUT     := out

.PHONY: demo test rust-test py-test build venv lint bench

build:
	$(CARGO) build --release --workspace --bins

$(VENV)/.stamp: tests/requirements.txt
	$(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip
	$(VPY) -m pip install --quiet -r tests/requirements.txt
	touch $@

venv: $(VENV)/.stamp

demo: build venv
	mkdir -p $(OUT)
	./target/release/clutch-sim engage --controller backstepping --out $(OUT)/engagement.csv
	$(VPY) env-py/python/clutch_env/plot.py $(OUT)/engagement.csv $(OUT)/engagement.png
	./target/release/clutch-sim open-loop --profile fig6 --out $(OUT)/open_loop.csv
	$(VPY) env-py/python/clutch_env/plot.py $(OUT)/open_loop.csv $(OUT)/open_loop.png
	@echo "wrote $(OUT)/engagement.{csv,png} and $(OUT)/open_loop.{csv,png}"

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --quiet -- -D warnings

# Release profile: the tests share their build with the demo and the Python extension.
rust-test:
	$(CARGO) test --release --workspace --all-targets

# The package is built from source by pip (maturin backend) on every run: never a stale build.
py-test: venv
	$(VPY) -m pip install --quiet ./env-py
	$(VPY) -m pytest -q tests/python

test: lint rust-test py-test

bench:
	$(CARGO) bench -p env-core --bench step
