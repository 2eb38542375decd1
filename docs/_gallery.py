"""sphinx-gallery hooks of the tutorials, in a module of their own so Sphinx can pickle its configuration."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

HERE = Path(__file__).resolve().parent
OUTPUT = Path(os.environ.get("OCNET_DOCS_TUTORIAL_OUT") or HERE / "_build" / "tutorial-output")
"""Where the tutorials write while the site is built (``$OCNET_DOCS_TUTORIAL_OUT``, default docs/_build)."""


class FigureFiles:
    """sphinx-gallery scraper for tutorials that save their figures as files (as ocnet's figure
    functions do, closing them): every new PNG under the tutorial's output folder is taken into the
    page after the code block that wrote it."""

    def __init__(self) -> None:
        self.seen: set[Path] = set()

    def __repr__(self) -> str:  # sphinx-gallery caches on the config's repr
        return "FigureFiles()"

    def __call__(self, block, block_vars, gallery_conf):
        from sphinx_gallery.scrapers import figure_rst

        out = _output_dir(block_vars["src_file"])
        new = sorted(p for p in out.rglob("*.png") if p not in self.seen) if out.exists() else []
        paths = []
        for png, dest in zip(new, block_vars["image_path_iterator"]):
            shutil.copyfile(png, dest)
            self.seen.add(png)
            paths.append(dest)
        return figure_rst(paths, gallery_conf["src_dir"])


def _output_dir(src_file: str) -> Path:
    return OUTPUT / Path(src_file).stem



def _argv(script_name: str, gallery_conf) -> list[str]:
    """Each tutorial runs in its fast mode, writing into its own folder under docs/_build."""
    out = _output_dir(script_name)
    shutil.rmtree(out, ignore_errors=True)
    return ["--fast", "--out", str(out)]


class ResetArgv:
    def __repr__(self) -> str:
        return "ResetArgv()"

    def __call__(self, gallery_conf, script_vars):
        return _argv(script_vars["src_file"], gallery_conf)
