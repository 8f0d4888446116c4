"""The bad-input corpus: every file in tests/bad_inputs/ must be refused with exit status 2 and
one line naming the field, its value and what is allowed (the file's '# expect:' line)."""

from pathlib import Path

import pytest

from tcpa.cli import main

CORPUS = sorted((Path(__file__).parent / "bad_inputs").glob("*.toml"))


def test_corpus_is_large():
    assert len(CORPUS) >= 30


@pytest.mark.parametrize("path", CORPUS, ids=lambda p: p.stem)
def test_bad_input_refused(path, tmp_path, capsys):
    expect = path.read_text().splitlines()[0].removeprefix("# expect: ")
    code = main(["run", str(path), "-o", str(tmp_path / "out"), "-q"])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1, err
    assert err.startswith("tcpa: error: ")
    assert expect in err, err
    assert not (tmp_path / "out").exists()  # refused before anything is written
