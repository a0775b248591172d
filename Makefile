# The two commands of the README: `make demo` (the upshift comparison) and `make test` (every test).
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

# The upshift with three classical controllers (python -m clutch_env demo): a table and out/upshift.png. It builds
# only what it runs: the package (maturin builds env-py with env-core and baselines), not clutch-sim or the server.
demo: install
	$(VPY) -m clutch_env demo --out $(OUT)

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

# The documentation site (MkDocs Material) in site/: the README as its home page (docs/index.md includes it), one page
# per registered Gymnasium id (docs/envs/, written first from the code: clutch_env._docs.write_pages, the prose in
# clutch_env/_ids.py), the model reference and tutorials of docs/, the Python API (mkdocstrings); --strict: no warnings.
# tests/requirements.txt brings MkDocs (the venv): no install step of its own. `make test` builds
# the site too (tests/python/test_docs_site.py) and checks rustdoc (`lint`).
docs: install
	$(VPY) -c "from clutch_env import _docs; _docs.write_pages('docs/envs')"
	$(VPY) -m mkdocs build --strict --quiet
