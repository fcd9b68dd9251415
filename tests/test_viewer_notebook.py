"""notebooks/02_viewer.ipynb runs headless, shows the viewer inline, and stops its server."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

NOTEBOOK = Path(__file__).resolve().parent.parent / "notebooks" / "02_viewer.ipynb"


@pytest.mark.slow
def test_notebook_runs_and_cleans_up() -> None:
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert all(c.outputs == [] for c in nb.cells if c.cell_type == "code"), "commit it with outputs cleared"
    client = nbclient.NotebookClient(nb, timeout=90, kernel_name="python3",
                                     resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()
    html = [o["data"]["text/html"] for c in nb.cells if c.cell_type == "code"
            for o in c.outputs if "data" in o and "text/html" in o["data"]]
    live = [h for h in html if re.search(r'<iframe src="http://127\.0\.0\.1:\d+/static/"', h)]
    assert len(live) == 2 and any("srcdoc=" in h for h in html)
    text = "".join(o.get("text", "") for c in nb.cells if c.cell_type == "code" for o in c.outputs)
    assert "refused: joint passive_rx" in text and "needle" in text and "disc" in text
    urls = {m for h in live for m in re.findall(r"http://127\.0\.0\.1:\d+/static/", h)}
    import urllib.request
    for url in urls:  # viewer.close() in the last cell stopped the server
        with pytest.raises(OSError):
            urllib.request.urlopen(url, timeout=2)
