"""Build-time generator (mkdocs-gen-files): the command-line reference, `cli.md`, from the
argparse parser the `tcpa` command uses (`tcpa.cli._parser()`): every subcommand, its help, its
usage line and each of its arguments with its help and default."""

from __future__ import annotations

import argparse
import os

import mkdocs_gen_files

from tcpa.cli import _parser

PAGE = "cli.md"
os.environ["COLUMNS"] = "88"  # argparse wraps usage and help to the terminal's width


def cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def subcommands(parser: argparse.ArgumentParser):
    """(name, help, parser) of each subcommand, in the parser's order."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield name, helps.get(name, ""), sub


def argument_rows(parser: argparse.ArgumentParser) -> list[str]:
    groups = {id(a): g for g in parser._mutually_exclusive_groups for a in g._group_actions}
    rows = []
    for a in parser._actions:
        if isinstance(a, argparse._HelpAction):
            continue
        if a.option_strings:
            names = ", ".join(f"`{o}`" for o in a.option_strings)
            if a.nargs != 0:
                metavar = a.metavar or a.dest.upper()
                names += f" `{metavar}`"
        else:
            names = f"`{a.metavar or a.dest}`" + (" (optional)" if a.nargs == "?" else "")
        notes = []
        if a.default not in (None, False, [], argparse.SUPPRESS):
            notes.append(f"default `{a.default}`")
        if isinstance(a, argparse._AppendAction):
            notes.append("may be repeated")
        if a.required:
            notes.append("required")
        g = groups.get(id(a))
        if g is not None:
            others = [o.option_strings[0] for o in g._group_actions if o is not a]
            notes.append(("required: " if g.required else "") + "exclusive with "
                         + ", ".join(f"`{o}`" for o in others))
        rows.append(f"| {names} | {cell(a.help or '')} | {cell('; '.join(notes))} |")
    return rows


def page() -> str:
    p = _parser()
    subs = list(subcommands(p))
    out = [
        "# Command-line reference",
        "",
        '!!! note "Generated from the code"',
        "    This page is generated when the site is built from the parser of the `tcpa` command "
        "(`tcpa.cli._parser()`); `tcpa --help` and `tcpa COMMAND --help` print the same.",
        "",
        cell(p.description or ""),
        "",
        "```text",
        p.format_help().rstrip(),
        "```",
        "",
        "| Command | What it does |",
        "| --- | --- |",
    ]
    out += [f"| [`tcpa {name}`](#{name}) | {cell(h)} |" for name, h, _ in subs]
    out += ["", "Exit status: 0 done; 2 a bad config or bad arguments (one line naming the key, "
            "its value and what is allowed); 3 an increment that did not converge after the "
            "cut-backs, or a study with a failed variant (the converged increments are kept); "
            "130 interrupted.", ""]
    for name, h, sub in subs:
        out += [
            f"## `tcpa {name}` {{ #{name} }}",
            "",
            cell(h[:1].upper() + h[1:]) + ".",
            "",
            "```text",
            sub.format_usage().rstrip(),
            "```",
            "",
            "| Argument | Help | Notes |",
            "| --- | --- | --- |",
            *argument_rows(sub),
            "",
        ]
    return "\n".join(out)


with mkdocs_gen_files.open(PAGE, "w") as fh:
    fh.write(page())
mkdocs_gen_files.set_edit_path(PAGE, "gen/cli_reference.py")
