"""MkDocs hook: the CLI reference page, generated at build time from the program.

`docs/cli.md` holds the marker ``<!-- cli-reference -->``; this hook replaces
it with the output of ``rubdyn --help`` and ``rubdyn CMD --help`` for every
command, run in-process with Typer's test runner, so the page cannot drift
from the program. Nothing is fetched: it only imports rubdyn.
"""

from __future__ import annotations

MARKER = "<!-- cli-reference -->"
PROGRAM = "rubdyn"
WIDTH = 100  # columns of the rendered help text


def _help(app, args: list[str]) -> str:
    from typer.testing import CliRunner

    result = CliRunner().invoke(
        app, [*args, "--help"], prog_name=PROGRAM, terminal_width=WIDTH, max_content_width=WIDTH, env={"NO_COLOR": "1"}
    )
    if result.exit_code != 0:
        raise RuntimeError(f"'{PROGRAM} {' '.join(args)} --help' exited with {result.exit_code}: {result.output}")
    return result.output.rstrip()


def cli_reference() -> str:
    """Markdown with the help text of the program and of each of its commands."""
    import typer

    from rubdyn.cli.app import app

    commands = list(typer.main.get_command(app).commands)
    lines = ["```text", _help(app, []), "```", ""]
    for name in commands:
        lines += [f"## `{PROGRAM} {name}`", "", "```text", _help(app, [name]), "```", ""]
    return "\n".join(lines)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Fill the CLI reference marker (mkdocs event hook)."""
    if MARKER in markdown:
        return markdown.replace(MARKER, cli_reference())
    return markdown
