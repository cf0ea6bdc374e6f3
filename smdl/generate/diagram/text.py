"""Making users' names safe inside DOT and Mermaid text.

A name may hold quotes, backslashes, ``<>{}|``, newlines, control characters or any
unicode; none of them may end a string early or be read as markup.
"""

from __future__ import annotations

import html


def visible(text: str) -> str:
    """``text`` with control characters other than newline written out as ``\\uXXXX``."""
    if text.isprintable():
        return text
    out = []
    for ch in text:
        if ch == "\n" or ch.isprintable():
            out.append(ch)
        elif ch == "\t":
            out.append(" ")
        else:
            out.append(f"\\u{ord(ch):04X}")
    return "".join(out)


def dot_string(text: str) -> str:
    """A DOT double-quoted label showing ``text`` literally (newlines as line breaks).

    Backslashes are doubled so that escape sequences such as ``\\N`` or ``\\l`` in
    a name are shown, not interpreted by Graphviz; ``&`` is written ``&amp;`` because
    Graphviz decodes entities in labels (a state named ``&amp;`` would be drawn ``&``).
    """
    return dot_id(text)


def dot_id(text: str) -> str:
    """A DOT double-quoted string (a label, a graph or subgraph name) shown literally.

    ``&`` is written ``&amp;`` here too: Graphviz copies what looks like an entity into
    its SVG as it is, so a graph named ``&#0;`` gave a ``<title>`` that is not XML.
    """
    text = visible(text).replace("&", "&amp;").replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return f'"{text}"'


# In HTML-like labels Graphviz's XML parser also trips on `]` (it reads `]]>` as the end of
# a CDATA section and rejects a lone `]` before a tag): written as a character reference.
# Graphviz also reads `\\` as one backslash there (after entities are decoded, so a
# character reference does not help): backslashes are doubled.
def dot_html(text: str) -> str:
    """Text for inside a Graphviz HTML-like label."""
    escaped = html.escape(visible(text).replace("\\", "\\\\"), quote=True).replace("]", "&#93;")
    return escaped.replace("\n", "<BR/>")


# Characters Mermaid might read as syntax; written as numeric entity codes (#35;).
_MERMAID_SPECIAL = frozenset('"#%&<>{}|:;[]()\\`=~*^$@!?+/\'')


def mermaid_text(text: str) -> str:
    """A label for Mermaid: syntax characters as entity codes, newlines as ``\\n``."""
    out = []
    for ch in visible(text):
        if ch == "\n":
            out.append("#92;n")
        elif ch in _MERMAID_SPECIAL:
            out.append(f"#{ord(ch)};")
        else:
            out.append(ch)
    return "".join(out)
