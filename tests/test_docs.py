"""The documentation site builds with `mkdocs build --strict` (broken links, missing API
references and a failing notebook cell fail it), and its generated references are complete: the
configuration reference has every key of `tcpa.config.SECTIONS`, the CLI reference every
subcommand and option of `tcpa.cli._parser()`, the notebook page its computed outputs.

Needs the `docs` extra (`pip install -e ".[docs]"`); skipped without it."""

from __future__ import annotations

import argparse
import html
import importlib.util
import os
import re
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest

from tcpa.cli import _parser
from tcpa.config import SECTIONS

ROOT = Path(__file__).resolve().parent.parent
TOOLS = ["mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python", "mkdocs_gen_files",
         "mkdocs_jupyter"]


def _missing() -> list[str]:
    out = []
    for name in TOOLS:
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:
            found = False
        if not found:
            out.append(name)
    return out


pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(bool(_missing()), reason="the docs tools are not installed (missing: "
                       f"{', '.join(_missing())}); pip install -e \".[docs]\""),
]


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("site")
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1", DISABLE_MKDOCS_2_WARNING="true")
    proc = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(out)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


def _page(site: Path, name: str) -> str:
    return (site / name / "index.html").read_text(encoding="utf-8")


def _ids(text: str) -> set[str]:
    return {html.unescape(i) for i in re.findall(r'<h[1-6][^>]* id="([^"]+)"', text)}


def test_config_reference_lists_every_key(site):
    text = _page(site, "config")
    ids = _ids(text)
    expected = {f"{name}.{f.name}" for name, cls in SECTIONS.items() for f in fields(cls)}
    keys = {i for i in ids if re.fullmatch(r"[a-z]+\.\w+", i)}
    assert keys == expected, (f"missing: {sorted(expected - keys)}; "
                              f"not in the schema: {sorted(keys - expected)}")
    assert set(SECTIONS) <= ids
    plain = html.unescape(re.sub(r"<[^>]+>", "", text))
    for key in expected:  # each key's bad-value line, as ConfigError words it: "key = value: ..."
        assert re.search(rf"{re.escape(key)} = .+?: must ", plain), key


def test_cli_reference_lists_every_subcommand_and_option(site):
    text = html.unescape(_page(site, "cli"))
    ids = _ids(text)
    sub = next(a for a in _parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) <= ids, sorted(set(sub.choices) - ids)
    for name, parser in sub.choices.items():
        for action in parser._actions:
            if isinstance(action, argparse._HelpAction):
                continue  # -h, --help: in the usage line
            for option in action.option_strings:
                assert f"<code>{option}</code>" in text, f"tcpa {name} {option}"


def test_api_and_included_pages(site):
    api = _ids(_page(site, "api/tcpa"))
    for name in ("tcpa.Config", "tcpa.simulation.simulate", "tcpa.results.Result",
                 "tcpa.results.load", "tcpa.studies.study", "tcpa.studies.StudyResult",
                 "tcpa.solve.stepping.StepFailure", "tcpa.maps.design_map", "tcpa.maps.MapResult"):
        assert name in api, name
    for page, module in (("api/results", "tcpa.results"), ("api/fem-model", "tcpa.fem.model"),
                         ("api/studies", "tcpa.studies"), ("api/maps", "tcpa.maps")):
        assert module in _ids(_page(site, page)), module
    assert "isometric" in _page(site, "load-modes")
    assert "screw" in _page(site, "periodic-cell")
    assert "pip install -e" in _page(site, "getting-started")


def test_notebook_page_has_computed_outputs(site):
    text = html.unescape(_page(site, "notebook"))
    assert "data:image/png" in text  # the plots, computed at build time
    assert re.search(r"stroke at 60 °C: homochiral -?\d", text)
