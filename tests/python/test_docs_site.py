"""`make docs`: the MkDocs (Material) site builds with no warnings (strict mode), with the
README as its home page, the tutorial notebook, the ecosystem page and the Python API. MkDocs,
its plugins and jupytext come with tests/requirements.txt: a missing one fails here."""

import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def test_site_builds_without_warnings(tmp_path):
    import mkdocs  # noqa: F401  (tests/requirements.txt)
    import mkdocstrings  # noqa: F401

    out = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(tmp_path)],
                         cwd=ROOT, capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, NO_MKDOCS_2_WARNING="1"))
    assert out.returncode == 0, out.stderr[-3000:]
    assert "WARNING" not in out.stderr, out.stderr[-3000:]
    assert (tmp_path / "api" / "index.html").exists() and (tmp_path / "index.html").exists()
    assert "ClutchVecEnv" in (tmp_path / "api" / "index.html").read_text()
    tutorial = (tmp_path / "tutorial" / "index.html").read_text()
    assert "Tutorial: from the env to a trained policy" in tutorial
    assert "text_representation" not in tutorial  # jupytext's front matter is the page's metadata
    assert "rl_zoo3.train" in (tmp_path / "ecosystem" / "index.html").read_text()
    home = (tmp_path / "index.html").read_text()
    for page in ("tutorial/", "ecosystem/", "MODEL/", "api/"):
        assert f'href="{page}"' in home, page  # in the navigation


def test_make_test_checks_rustdoc_and_builds_the_site():
    import shutil

    if shutil.which("make") is None:
        import pytest

        pytest.skip("no make")
    lines = subprocess.run(["make", "-n", "--no-print-directory", "test"], cwd=ROOT, capture_output=True,
                           text=True, check=True).stdout.splitlines()
    assert any('RUSTDOCFLAGS="-D warnings"' in line and "cargo doc --workspace --no-deps" in line for line in lines)
    assert any("pytest" in line and "tests/python" in line for line in lines)  # with this file's site build
    assert not any("pip install" in line and "mkdocs" in line for line in lines)  # in tests/requirements.txt
    requirements = open(os.path.join(ROOT, "tests", "requirements.txt")).read()
    for package in ("mkdocs-material", "mkdocstrings[python]", "jupytext", "nbclient", "ipykernel"):
        assert package in requirements, package
