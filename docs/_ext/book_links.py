"""Citations in running text as links: "erratum 13", "§d.5", "Slotine & Li 1991".

The pages, notebooks and docstrings cite the errata, the docs' lettered sections and the
literature in plain words, so that they read the same on GitHub, in JupyterLab and in
``help()``. In the book each citation becomes a link, with the source text untouched:

* "erratum N", "errata N–M, K and L": each number links to the heading "Erratum N" of
  ``errata.md``;
* "§x.y" (x = b…f) and its chains ("§d.4–d.5", "§c.1-c.4", "§f.1–§f.3"): each section
  links to the heading "x.y …" of the page that owns the letter (``docs/README.md``: b
  models, c algorithms, d lyapunov, e integrator, f scenarios);
* an author-year citation of a work in ``references.bib`` ("Canudas de Wit et al. (1995)",
  "Khalil 2002") links to its entry on the bibliography page.

The targets are collected from the section titles when each page is read; the text is
rewritten at write time (a post-transform), outside code, maths, titles and existing
links. A citation whose target does not exist is a build warning (so ``-W`` fails), the
same rule ``tests/test_docs.py`` applies to the Markdown sources.
"""

from __future__ import annotations

import re

from docutils import nodes
from sphinx import addnodes
from sphinx.application import Sphinx
from sphinx.transforms.post_transforms import SphinxPostTransform
from sphinx.util import logging

logger = logging.getLogger(__name__)

#: the page owning each section letter (docs/README.md, "sections" column)
LETTER_PAGE = {"b": "models", "c": "algorithms", "d": "lyapunov", "e": "integrator",
               "f": "scenarios"}
ERRATA_PAGE = "errata"
BIBLIOGRAPHY_PAGE = "bibliography"

#: bibliography key → the authors as the docs write them (the year is the key's last digits)
AUTHORS = {
    "canudas1995": r"Canudas(?: de Wit)?(?:,? Olsson, Åström,? (?:&|and) Lischinsky| et al\.)",
    "olsson1998": r"Olsson(?:, Åström, Canudas de Wit, Gäfvert (?:&|and) Lischinsky| et al\.)",
    "astrom2008": r"Åström (?:&|and) Canudas de Wit",
    "dupont2002": r"Dupont et al\.",
    "slotine1991": r"Slotine (?:&|and) Li",
    "khalil2002": r"Khalil",
    "ioannou1996": r"Ioannou (?:&|and) Sun",
    "sadegh1990": r"Sadegh (?:&|and) Horowitz",
    "strang1968": r"Strang",
    "narendra1987": r"Narendra (?:&|and) Annaswamy",
    "tan1999": r"Tan (?:&|and) Kanellakopoulos",
    "lee2000": r"Lee (?:&|and) Teng",
}

_NUMBER_LIST = r"\d+(?:\s*[–-]\s*\d+)?(?:\s*(?:,|and)\s*\d+(?:\s*[–-]\s*\d+)?)*"
_ERRATA = re.compile(rf"\b[Ee]rrat(?:um|a)\s+({_NUMBER_LIST})")
_SECTION = re.compile(r"§([b-f])\.(\d+[a-z]?)(?:(\s*[–-]\s*)(§?)(?:([b-f])\.)?(\d+[a-z]?))?")
_WORKS = re.compile("|".join(rf"(?P<{key}>\b{authors},?\s*(?:\({key[-4:]}\)|{key[-4:]}))"
                             for key, authors in AUTHORS.items()))

_ERRATUM_TITLE = re.compile(r"Erratum (\d+)$")
_SECTION_TITLE = re.compile(r"([b-f])\.(\d+[a-z]?)(?![\w.])")

#: text inside these is never rewritten
_SKIP = (nodes.reference, nodes.literal, nodes.literal_block, nodes.math, nodes.math_block,
         nodes.raw, nodes.title, nodes.target, nodes.comment, nodes.citation, nodes.label,
         addnodes.pending_xref, addnodes.desc_signature, addnodes.toctree, nodes.FixedTextElement)


def collect_targets(app: Sphinx, doctree: nodes.document) -> None:
    """Note the errata and lettered sections of the page just read."""
    env = app.env
    docname = env.docname
    targets = _targets(env)
    for section in doctree.findall(nodes.section):
        title = section[0].astext() if section.children else ""
        key = None
        if docname == ERRATA_PAGE and (m := _ERRATUM_TITLE.match(title)):
            key = f"erratum {m.group(1)}"
        elif (m := _SECTION_TITLE.match(title)) and LETTER_PAGE[m.group(1)] == docname:
            key = f"§{m.group(1)}.{m.group(2)}"
        if key and section["ids"]:
            # the GitHub-style slug (myst_heading_anchors) is the id a Markdown link names
            targets[key] = (docname, section.get("slug") or section["ids"][0], title)


def _targets(env) -> dict:
    """``{"erratum 13" or "§d.5": (docname, anchor, title)}``, kept in the environment."""
    if not hasattr(env, "book_link_targets"):
        env.book_link_targets = {}
    return env.book_link_targets


def purge_targets(app: Sphinx, env, docname: str) -> None:
    targets = _targets(env)
    for key in [k for k, (doc, _, _) in targets.items() if doc == docname]:
        del targets[key]


def merge_targets(app: Sphinx, env, docnames, other) -> None:
    _targets(env).update(_targets(other))


def _spans(text: str):
    """Yield ``(start, end, key)`` of every citation in ``text``, in order.

    ``key`` is "erratum N", "§x.y" or "cite KEY"; ``text[start:end]`` is the link's text.
    """
    found = []
    for m in _ERRATA.finditer(text):
        numbers = list(re.finditer(r"\d+", m.group(1)))
        single = len(numbers) == 1
        for number in numbers:
            # "erratum 13" links as a whole; in "errata 10–12, 14" each number links
            start = m.start() if single else m.start(1) + number.start()
            found.append((start, m.start(1) + number.end(), f"erratum {number.group(0)}"))
    for m in _SECTION.finditer(text):
        letter, first, _dash, _mark, second_letter, second = m.groups()
        found.append((m.start(), m.start(2) + len(first), f"§{letter}.{first}"))
        if second:                        # "–d.5", "-c.4", "–§f.3": linked from its § or letter
            found.append((m.start(4), m.end(6), f"§{second_letter or letter}.{second}"))
    for m in _WORKS.finditer(text):
        found.append((m.start(), m.end(), f"cite {m.lastgroup}"))
    found.sort()
    last = -1
    for start, end, key in found:
        if start >= last:                 # overlapping matches: the first one wins
            yield start, end, key
            last = end


class CitationLinks(SphinxPostTransform):
    """Rewrite the citations of every Text node outside code, maths, titles and links."""

    default_priority = 900

    def run(self, **kwargs) -> None:
        targets = _targets(self.env)
        for text_node in list(self.document.findall(nodes.Text)):
            if self._skipped(text_node):
                continue
            text = str(text_node)
            spans = list(_spans(text))
            if not spans:
                continue
            pieces, pos = [], 0
            for start, end, key in spans:
                uri = self._uri(key, targets, text_node)
                if uri is None:
                    continue
                pieces.append(nodes.Text(text[pos:start]))
                link = nodes.reference(text[start:end], text[start:end], internal=True,
                                       refuri=uri, classes=["book-citation"])
                pieces.append(link)
                pos = end
            if not pieces:
                continue
            pieces.append(nodes.Text(text[pos:]))
            text_node.parent.replace(text_node, [p for p in pieces if p.astext() or
                                                 isinstance(p, nodes.reference)])

    @staticmethod
    def _skipped(node) -> bool:
        parent = node.parent
        while parent is not None:
            if isinstance(parent, _SKIP):
                return True
            parent = parent.parent
        return False

    def _uri(self, key: str, targets: dict, where) -> str | None:
        builder = self.app.builder
        if key.startswith("cite "):
            target_doc, anchor = BIBLIOGRAPHY_PAGE, "cite-" + key[5:]
            if target_doc not in self.env.all_docs:
                return None
        elif key in targets:
            target_doc, anchor, _ = targets[key]
        else:
            logger.warning("book_links: %r cites no existing heading", key, location=where,
                           type="book_links", subtype="missing")
            return None
        if target_doc == self.env.docname:
            return "#" + anchor
        return builder.get_relative_uri(self.env.docname, target_doc) + "#" + anchor


def setup(app: Sphinx) -> dict:
    app.connect("doctree-read", collect_targets)
    app.connect("env-purge-doc", purge_targets)
    app.connect("env-merge-info", merge_targets)
    app.add_post_transform(CitationLinks)
    return {"parallel_read_safe": True, "parallel_write_safe": True, "env_version": 1}
