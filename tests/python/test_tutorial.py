"""The tutorial (docs/tutorial.md, a jupytext notebook) runs as a notebook, cell by cell, in a
Jupyter kernel, with a tiny training budget (``CLUTCH_TUTORIAL_STEPS``): make the env, run the
baselines, train, evaluate, plot (issue #14)."""

import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
TUTORIAL = os.path.join(ROOT, "docs", "tutorial.md")


def test_tutorial_notebook_executes(tmp_path, monkeypatch):
    jupytext = pytest.importorskip("jupytext")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    notebook = jupytext.read(TUTORIAL)
    code = [c for c in notebook.cells if c.cell_type == "code"]
    assert len(code) >= 6
    monkeypatch.setenv("CLUTCH_TUTORIAL_STEPS", "2048")  # one PPO update of the shipped settings
    monkeypatch.setenv("MPLBACKEND", "module://matplotlib_inline.backend_inline")
    nbclient.NotebookClient(notebook, timeout=600, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    text = "".join(o.get("text", "") for c in code for o in c.outputs if o.output_type == "stream")
    for expected in ("Backstepping: success", "Ramp: success", "Pi: success", "trained for 2048 steps",
                     "PPO: success", "action 0: success 1"):
        assert expected in text, text
    images = [o for c in code for o in c.outputs if o.output_type == "display_data" and "image/png" in o.data]
    assert len(images) == 2  # the engagement traces and the returns
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors
