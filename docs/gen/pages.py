"""Build-time generator (mkdocs-gen-files): the pages that include text kept elsewhere in the
repository, so that nothing is copied by hand:

- `getting-started.md`: the README's install / run / test commands and its "From Python" session;
- `load-modes.md`, `periodic-cell.md`: those sections of docs/model.md;
- `notebook.ipynb`: examples/notebook.ipynb, which mkdocs-jupyter executes and renders.

A change to the README or to docs/model.md shows on the next build; a README or model.md whose
structure no longer has what a page takes from it fails the build here.
"""

from __future__ import annotations

import re
from pathlib import Path

import mkdocs_gen_files

ROOT = Path(__file__).resolve().parents[2]
README = (ROOT / "README.md").read_text(encoding="utf-8")
MODEL = (ROOT / "docs" / "model.md").read_text(encoding="utf-8")


def section(text: str, heading: str, level: int = 2) -> str:
    """The body of the Markdown section `heading` (up to the next heading of the same level)."""
    marks = "#" * level
    m = re.search(rf"^{marks} {re.escape(heading)}[ \t]*\n(.*?)(?=^#{{1,{level}}} |\Z)", text, re.M | re.S)
    if m is None:
        raise RuntimeError(f"docs/gen/pages.py: no section {marks} {heading!r} to include")
    return m.group(1).strip("\n")


def code_block(text: str, lang: str) -> str:
    """The first fenced code block of `lang` in text, fences included."""
    m = re.search(rf"^```{lang}\n.*?^```$", text, re.M | re.S)
    if m is None:
        raise RuntimeError(f"docs/gen/pages.py: no ```{lang} block to include")
    return m.group(0)


def demote(body: str) -> str:
    """A section's subheadings one level up, since the section becomes a page."""
    return re.sub(r"^###(#*) ", r"##\1 ", body, flags=re.M)


getting_started = f"""# Getting started

Install (Python ≥ 3.11; wheels only, no compiler needed), run the paper's validation coil, and
run the tests, from a clone of the repository:

{code_block(README, "bash")}

`tcpa run` writes its results into `./results/`: `curve.csv` (one row per converged
increment), `summary.json`, `stroke.png`, `fields.xdmf` + `fields.h5` (for
[ParaView](paraview.md)) and `config.resolved.toml`. To run your own case, start from the
default config (`tcpa config --default > my.toml`; every key is in the
[configuration reference](config.md)) and run `tcpa run my.toml -o DIR`; the
[command-line reference](cli.md) has every command and option.

The quick subset of the tests, for while you work: `python -m pytest -q -m "not slow"`.
The documentation: `pip install -e ".[docs]"`, then `mkdocs build --strict` (or `mkdocs serve`).

## From Python

The library is the product; the command line is a thin layer on it.

{code_block(section(README, "From Python"), "python")}

`Config` is the validated, frozen configuration (a bad value raises the same one-line
`ConfigError` as a bad file); `simulate` runs one case in memory and returns a `Result`; `load`
reads a result folder back; `study` runs one of the paper's [studies](studies.md). See the
[Python API](api/tcpa.md) and the [example notebook](notebook.ipynb).
"""

INCLUDED = {
    "load-modes.md": ("Load modes", "load-modes"),
    "periodic-cell.md": ("The helical-periodic cell", "the-helical-periodic-cell"),
}

with mkdocs_gen_files.open("getting-started.md", "w") as fh:
    fh.write(getting_started)

for page, (heading, anchor) in INCLUDED.items():
    with mkdocs_gen_files.open(page, "w") as fh:
        fh.write(f"# {heading}\n\n"
                 f'!!! info ""\n    This page is the section "{heading}" of '
                 f"[The model](model.md#{anchor}), included when the site is built.\n\n"
                 + demote(section(MODEL, heading)) + "\n")
    mkdocs_gen_files.set_edit_path(page, "model.md")

with mkdocs_gen_files.open("notebook.ipynb", "w") as fh:
    fh.write((ROOT / "examples" / "notebook.ipynb").read_text(encoding="utf-8"))
