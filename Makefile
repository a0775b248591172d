# The two commands of the README: `make demo` (main job) and `make test` (every test).
# Both install what they need: the Python venv in .venv (uv's cache lives outside the clone),
# the release build of the workspace and the `clutch_env` package in the venv.

PY      ?= python3
VENV    := .venv
VPY     := $(VENV)/bin/python
CARGO   ?= cargo
OUT     := out

.PHONY: demo test rust-test py-test build venv install lint bench docs

build:
	$(CARGO) build --release --workspace --bins

# uv installs the requirements (parallel downloads, a cache that keeps the wheels: ≈ 50 s on a
# fresh machine and ≈ 10 s from its cache, against ≈ 3 min for pip, BENCHMARKS.md "The suite's
# time"); the venv keeps pip for the package's own build below and for users.
$(VENV)/.stamp: tests/requirements.txt
	$(PY) -m venv $(VENV)
	$(VPY) -m pip install --quiet --upgrade pip uv
	$(VENV)/bin/uv pip install --quiet --python $(VPY) -r tests/requirements.txt
	touch $@

venv: $(VENV)/.stamp

# The package is built from source by pip (maturin backend) on every run: never a stale build.
# The venv's maturin builds it (no isolated build env to download and install each time).
install: venv
	$(VPY) -m pip install --quiet --no-build-isolation ./env-py

demo: build install
	mkdir -p $(OUT)
	./target/release/clutch-sim engage --controller backstepping --out $(OUT)/engagement.csv
	$(VPY) env-py/python/clutch_env/plot.py $(OUT)/engagement.csv $(OUT)/engagement.png
	./target/release/clutch-sim open-loop --profile fig6 --out $(OUT)/open_loop.csv
	$(VPY) env-py/python/clutch_env/plot.py $(OUT)/open_loop.csv $(OUT)/open_loop.png
	@echo "wrote $(OUT)/engagement.{csv,png} and $(OUT)/open_loop.{csv,png}"
	@echo "--- the Gymnasium front ---"
	$(VPY) -m clutch_env demo

lint:
	$(CARGO) fmt --all -- --check
	$(CARGO) clippy --workspace --all-targets --quiet -- -D warnings
	RUSTDOCFLAGS="-D warnings" $(CARGO) doc --workspace --no-deps --quiet

# Release profile: the tests share their build with the demo and the Python extension.
rust-test:
	$(CARGO) test --release --workspace --all-targets

py-test: install
	$(VPY) -m pytest -q tests/python

# The package first, so that a failing check or Rust test never leaves .venv without it;
# then the checks and tests in this order (one at a time, also under `make -j`).
test:
	$(MAKE) install
	$(MAKE) lint
	$(MAKE) rust-test
	$(MAKE) py-test

bench:
	$(CARGO) bench -p env-core --bench step

# The documentation site (MkDocs Material) in site/: the README as its home page (docs/index.md includes it), the model
# reference and tutorials of docs/, the Python API (mkdocstrings); --strict: no warnings.
# tests/requirements.txt brings MkDocs (the venv): no install step of its own. `make test` builds
# the site too (tests/python/test_docs_site.py) and checks rustdoc (`lint`).
docs: install
	$(VPY) -m mkdocs build --strict --quiet
