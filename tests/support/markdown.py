"""The fenced code blocks of a Markdown page, for the tests that run a page's examples."""

from __future__ import annotations


def fenced(text: str, language: str) -> list[str]:
    """The bodies of the page's fenced blocks of ``language`` (``""``: blocks with none), in
    order, each with its lines' ends."""
    blocks, body, inside = [], [], None
    for line in text.splitlines(keepends=True):
        if line.startswith("```"):
            if inside is None:
                inside, body = line[3:].strip(), []
            else:
                if inside == language:
                    blocks.append("".join(body))
                inside = None
        elif inside is not None:
            body.append(line)
    return blocks
