"""The examples in the docstrings and in the README run and show what they say."""

import doctest
import importlib
import pathlib
import re

import pytest

MODULES = ["frictionlab.params", "frictionlab.friction", "frictionlab.signals",
           "frictionlab.controllers", "frictionlab.simulate", "frictionlab.rfnn",
           "frictionlab.config", "frictionlab.lab.sim", "frictionlab.experiments.canudas1995"]


@pytest.mark.parametrize("name", MODULES)
def test_docstring_examples(name, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    module = importlib.import_module(name)
    if name == "frictionlab.simulate":          # the package attribute is the function
        module = importlib.import_module("sys").modules[name]
    result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0
    assert result.attempted > 0, f"{name} has no examples"


def test_readme_python_blocks_run(monkeypatch, tmp_path):
    readme = pathlib.Path(__file__).resolve().parents[1] / "README.md"
    blocks = re.findall(r"```python\n(.*?)```", readme.read_text(), flags=re.S)
    assert len(blocks) >= 2
    monkeypatch.chdir(tmp_path)
    namespace = {}
    for code in blocks:
        exec(compile(code.replace('duration=20.0', 'duration=12.0')
                     .replace('duration=10.0', 'duration=1.0'), "README.md", "exec"), namespace)
    assert namespace["r"].n_samples == 250


# -- the project's documentation in docs/: citations, links, derivations ------------------------

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
THIS = pathlib.Path(__file__).resolve().relative_to(ROOT).as_posix()
#: the section letter each docs page owns (docs/README.md)
LETTER_PAGE = {"b": "models.md", "c": "algorithms.md", "d": "lyapunov.md", "e": "integrator.md",
               "f": "scenarios.md"}
TEXT_SUFFIXES = {".md", ".py", ".pyx", ".pxd", ".ipynb", ".toml", ".txt", ".c", ".cfg", ".yml",
                 ".yaml", ".json", ".build", ".rst", ""}


def _tracked_text_files():
    """(path, text) of every tracked text file except this one; notebooks as their cell sources."""
    import json
    import subprocess

    names = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\n")
    out = []
    for name in filter(None, names):
        path = ROOT / name
        if name == THIS or path.suffix not in TEXT_SUFFIXES or not path.is_file():
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        if "\0" in text:
            continue
        if path.suffix == ".ipynb":
            cells = json.loads(text)["cells"]
            text = "\n".join("".join(c["source"]) if isinstance(c["source"], list) else c["source"]
                             for c in cells)
        out.append((name, text))
    return out


def _headings(path: pathlib.Path) -> list:
    """Heading texts of a Markdown file, outside fenced code blocks."""
    heads, fenced = [], False
    for line in path.read_text(encoding="utf-8").splitlines():
        if line.lstrip().startswith("```"):
            fenced = not fenced
        elif not fenced and (m := re.match(r"#{1,6}\s+(.*?)\s*#*\s*$", line)):
            heads.append(m.group(1))
    return heads


def _slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.replace("`", "").lower()).replace(" ", "-")


def _anchors(path: pathlib.Path) -> set:
    seen, out = {}, set()
    for h in _headings(path):
        s = _slug(h)
        n = seen.get(s, 0)
        out.add(s if n == 0 else f"{s}-{n}")
        seen[s] = n + 1
    return out


def _has_section(page: str, letter: str, sub: str | None) -> bool:
    path = DOCS / page
    if not path.is_file():
        return False
    pattern = rf"{letter}\.{re.escape(sub)}(?![\w.])" if sub else rf"{letter}\.\d"
    return any(re.match(pattern, h) for h in _headings(path))


#: "docs/<page>.md §x.y", then chained "…, §x.z", "…–x.w", "step 7", "items 1–3"
_DOC_CITE = re.compile(r"docs/(\w+\.md)\s+§([a-z])(?:\.(\d+[a-z]?))?")
_CHAIN_SKIP = re.compile(r"\s*(?:steps?|items?)\s+\d+(?:\s*[-–]\s*\d+)?(?:\s*,\s*\d+(?![.\d]))*")
_CHAIN_REF = re.compile(r"\s*(,|–|-|and)\s*(§?)([a-z])\.(\d+[a-z]?)")


def _doc_citations(text: str):
    """Yield (page, letter, sub, excerpt) for every docs section citation, chained ones included."""
    for m in _DOC_CITE.finditer(text):
        page, letter, sub = m.groups()
        excerpt = text[m.start():m.end() + 40].split("\n")[0]
        yield page, letter, sub, excerpt
        rest = text[m.end():]
        while True:
            if (k := _CHAIN_SKIP.match(rest)):
                rest = rest[k.end():]
                continue
            k = _CHAIN_REF.match(rest)
            if not k or (not k.group(2) and k.group(1) not in "–-"):
                break
            yield page, k.group(3), k.group(4), excerpt
            rest = rest[k.end():]


_ERRATA = re.compile(r"\b[Ee]rrat(?:um|a)\s+(\d+(?:\s*[–-]\s*\d+)?(?:\s*(?:,|and)\s*\d+"
                     r"(?:\s*[–-]\s*\d+)?)*)")


def _erratum_numbers(text: str):
    """Yield (number, excerpt) for "erratum N", "errata N–M, K" citations."""
    for m in _ERRATA.finditer(text):
        excerpt = m.group(0)
        for part in re.split(r"\s*(?:,|and)\s*", m.group(1)):
            ends = [int(x) for x in re.split(r"\s*[–-]\s*", part)]
            for n in range(ends[0], ends[-1] + 1):
                yield n, excerpt


def test_doc_citation_parsers_find_what_they_should():
    text = ("see docs/lyapunov.md §d.4–d.5 and docs/algorithms.md §c.3 step 8, §d.7; "
            "docs/scenarios.md §f.2a item 1; docs/models.md §b")
    got = [(p, letter, s) for p, letter, s, _ in _doc_citations(text)]
    assert got == [("lyapunov.md", "d", "4"), ("lyapunov.md", "d", "5"),
                   ("algorithms.md", "c", "3"), ("algorithms.md", "d", "7"),
                   ("scenarios.md", "f", "2a"), ("models.md", "b", None)]
    assert not _has_section("algorithms.md", "d", "7")        # the chained §d.7 is caught
    nums = [n for n, _ in _erratum_numbers("errata 4, 10–12 fixed; erratum 24, spec; Errata 1-2")]
    assert nums == [4, 10, 11, 12, 24, 1, 2]
    assert _slug("c.3 SMC_OB, paper laws: what (really) holds") == \
        "c3-smc_ob-paper-laws-what-really-holds"


def test_every_docs_section_citation_resolves():
    bad = []
    for name, text in _tracked_text_files():
        for page, letter, sub, excerpt in _doc_citations(text):
            if not _has_section(page, letter, sub):
                bad.append(f"{name}: {excerpt!r} (no section {letter}{'.' + sub if sub else ''} "
                           f"in docs/{page})")
    assert not bad, "\n".join(bad)


def test_every_docs_path_mentioned_exists():
    bad = [f"{name}: {m.group(0)}" for name, text in _tracked_text_files()
           for m in re.finditer(r"(?<![\w/.-])docs/[\w/.-]*\w\.(?:md|py|png)\b", text)
           if not (ROOT / m.group(0)).exists()]
    assert not bad, "\n".join(bad)


def test_every_erratum_citation_resolves():
    headings = {h for h in _headings(DOCS / "errata.md")}
    assert {f"Erratum {n}" for n in range(1, 30)} <= headings
    bad = [f"{name}: {excerpt!r} → {n}" for name, text in _tracked_text_files()
           for n, excerpt in _erratum_numbers(text) if f"Erratum {n}" not in headings]
    assert not bad, "\n".join(bad)


def test_bare_section_references_in_docs_resolve():
    # inside docs/, "§d.5" without a page means the page that owns the letter
    bad = []
    for path in sorted(DOCS.glob("*.md")):
        text = path.read_text(encoding="utf-8")
        for m in re.finditer(r"§([b-f])\.(\d+[a-z]?)(?:\s*[–-]\s*(?:§?[b-f]\.)?(\d+[a-z]?))?",
                             text):
            letter, first, last = m.groups()
            for sub in filter(None, (first, last)):
                if not _has_section(LETTER_PAGE[letter], letter, sub):
                    bad.append(f"{path.name}: {m.group(0)}")
    assert not bad, "\n".join(bad)


def _markdown_links(text: str):
    return re.findall(r"\]\(([^)\s]+)\)", text)


def test_docs_links_resolve():
    # every relative link in docs/ and every link into docs/ from anywhere: file and anchor exist
    bad, checked = [], 0
    for name, text in _tracked_text_files():
        base = (ROOT / name).parent
        for target in _markdown_links(text):
            if re.match(r"[a-z]+:", target):
                continue
            path_part, _, anchor = target.partition("#")
            dest = (base / path_part).resolve() if path_part else (ROOT / name).resolve()
            in_docs = DOCS in dest.parents or dest == DOCS
            if not (name.startswith("docs/") or in_docs):
                continue
            checked += 1
            if not dest.exists():
                bad.append(f"{name}: {target} (no such file)")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{name}: {target} (no such heading)")
    assert checked > 50
    assert not bad, "\n".join(bad)


def test_docs_pages_exist_with_their_sections():
    for page, letter, subs in (("models.md", "b", "1234"), ("algorithms.md", "c", "12345"),
                               ("lyapunov.md", "d", "123456789"), ("integrator.md", "e", "123"),
                               ("scenarios.md", "f", "123")):
        for sub in subs:
            assert _has_section(page, letter, sub), f"docs/{page} lacks §{letter}.{sub}"
    assert _has_section("scenarios.md", "f", "2a")
    heads = _headings(DOCS / "canudas1995.md")
    assert all(any(h.startswith(f"E{i} ") for h in heads) for i in range(1, 9))
    for page in ("README.md", "errata.md", "benchmarks.md"):
        assert (DOCS / page).is_file()


def test_nothing_cites_documents_outside_the_repository():
    # the names of the design documents the project was built from, which users do not have
    # (spelled in pieces so that this file does not cite them itself)
    names = ["controllers", "lugre-experiments", "bench-workload"]
    forbidden = re.compile("|".join([r"\.\./" + "shared", "spec" + " §"]
                                    + [re.escape(n + ".md") for n in names]))
    bad = [f"{name}:{i}: {line.strip()[:100]}" for name, text in _tracked_text_files()
           for i, line in enumerate(text.splitlines(), 1) if forbidden.search(line)]
    assert not bad, f"{len(bad)} lines:\n" + "\n".join(bad)


def _lyapunov_checks():
    pytest.importorskip("sympy")
    spec = importlib.util.spec_from_file_location("lyapunov_checks",
                                                  DOCS / "scripts" / "lyapunov_checks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["d.1 J ṡ and (13)", "d.3 residual = −ΦᵀMΦ, minors",
                                  "d.4 known parameters", "d.5 PSV", "erratum 28 steady state",
                                  "d.6 boundary layer", "d.6 dead zone", "d.6 leakage"])
def test_lyapunov_derivations_hold(name):
    # docs/lyapunov.md §d.9: each identity of the page, checked symbolically
    assert _lyapunov_checks().CHECKS[name]() is True


def _doc_text(page):
    return (DOCS / page).read_text(encoding="utf-8")


def test_numbers_the_docs_state_are_the_package_values():
    # each number computed here from its formula and the package's parameters; the docs must
    # show it (formatted as the docs round it)
    import math
    import frictionlab as fl

    p = fl.TABLE1_CORRECTED
    f = p.friction
    T = 0.004
    models, lyap = _doc_text("models.md"), _doc_text("lyapunov.md")
    checks = [
        (models, f"{f.Fc / f.sigma0:.4f}"),                                   # presliding, rad
        (models, f"{math.sqrt(f.sigma0 / p.J):.1f}"),                         # bristle mode
        (models, f"{(f.sigma1 + f.sigma2) / (2 * math.sqrt(f.sigma0 * p.J)):.3f}"),
        (models, f"{2 * f.Fc / (f.sigma0 * T):.1f}"),                          # Euler limit
        (models, f"{fl.ActuatorParams().u_max:.3f}"),
        (models, f"{fl.SensorParams().filter_pole(T):.4f}"),
        (models, f"{2 * math.pi / 8000 / T:.3f}"),                             # q/T
        (models, f"{fl.ActuatorParams(dac_bits=12).dac_step * 0.5208 * 1e3:.2f}"),
        (lyap, f"{4 * 0.02 * f.Fc / (3 * f.sigma1 ** 2):.2f}"),                # |ω| < f* τmin
        (lyap, f"{4 * 0.02 * f.Fc / (3 * (1.3 * f.sigma1) ** 2):.2f}"),
        (lyap, f"{math.sqrt(f.sigma0 * 3 / p.J):.1f}"),                        # PSV ω_n
        (_doc_text("algorithms.md"), f"{2 * f.F_max / f.sigma0:.4f}"),         # z_max
    ]
    missing = [value for text, value in checks if value not in text]
    assert not missing


def test_canudas_page_states_the_closed_forms():
    # docs/canudas1995.md: E1 Stribeck values, E2 and E4 closed forms, from the formulas alone
    import math

    s0, s1, s2, Fc, Fs, vs = 1e5, math.sqrt(1e5), 0.4, 1.0, 1.5, 1e-3
    S = lambda v: Fc + (Fs - Fc) * math.exp(-(v / vs) ** 2)      # noqa: E731
    text = _doc_text("canudas1995.md")
    v = 2e-3
    values = [f"{S(u) + s2 * u:.4f}" for u in (1e-4, 5e-4, 1e-3, 2e-3, 5e-3, 1e-2, 0.1)]
    values += [f"{(s1 + s2) * v:.4f}", f"{S(v) / (s0 * v) * 1e3:.3f}", f"{S(v) + s2 * v:.5f}",
               f"{-Fs / s0 * math.log(1 - 1.425 / Fs) * 1e6:.1f}",
               f"{Fs / s0 * math.log((1 + 0.95) / (1 - 0.95)) * 1e6:.1f}",
               f"{s2 - s1 * (Fs - Fc) / Fc:.1f}"]
    assert [x for x in values if x not in text] == []


# -- the course folder stands alone ---------------------------------------------------------------

#: A path into the source repository's own folders, which a course folder does not carry.
_REPO_PATH = re.compile(r"(?<![\w./-])(?:\.\./)*(?:tests|tools|examples|firmware|\.ci|frictionlab)"
                        r"/[\w./*-]*")
def _course_texts(root: pathlib.Path):
    """(relative name, text) of every Markdown page and notebook below ``root``."""
    import json

    for path in sorted(root.rglob("*")):
        if path.suffix == ".md":
            yield path, path.read_text(encoding="utf-8")
        elif path.suffix == ".ipynb":
            cells = json.loads(path.read_text(encoding="utf-8"))["cells"]
            yield path, "\n".join("".join(c["source"]) if isinstance(c["source"], list)
                                  else c["source"] for c in cells)


def _outside_citations(root: pathlib.Path):
    """Links and path citations in the pages below ``root`` that do not resolve inside it."""
    bad = []
    for path, text in _course_texts(root):
        name = path.relative_to(root).as_posix()
        for target in _markdown_links(text):
            if re.match(r"[a-z]+:", target) or target.startswith("#"):
                continue
            path_part, _, anchor = target.partition("#")
            dest = (path.parent / path_part).resolve()
            if root.resolve() not in dest.parents or not dest.exists():
                bad.append(f"{name}: link {target}")
            elif anchor and dest.suffix == ".md" and anchor not in _anchors(dest):
                bad.append(f"{name}: link {target} (no such heading)")
        for m in _REPO_PATH.finditer(text):
            bad.append(f"{name}: cites {m.group(0)}")
        for m in re.finditer(r"(?<![\w/.-])docs/[\w/.-]*\w\.(?:md|py|png)\b", text):
            if not (root / m.group(0)).exists():
                bad.append(f"{name}: cites {m.group(0)}")
    return bad


def test_the_citation_check_finds_what_leaves_the_folder(tmp_path):
    (tmp_path / "docs").mkdir()
    (tmp_path / "docs" / "a.md").write_text(
        "# A\n[b](b.md#b) [gone](../frictionlab/config.py) [web](https://x.org) "
        "`tests/test_x.py` and docs/b.md, docs/c.md\n", encoding="utf-8")
    (tmp_path / "docs" / "b.md").write_text("# B\n[a](a.md#nothing)\n", encoding="utf-8")
    assert _outside_citations(tmp_path) == [
        "docs/a.md: link ../frictionlab/config.py", "docs/a.md: cites ../frictionlab/config.py",
        "docs/a.md: cites tests/test_x.py", "docs/a.md: cites docs/c.md",
        "docs/b.md: link a.md#nothing (no such heading)"]


def test_a_written_course_folder_cites_nothing_outside_itself(tmp_path):
    from frictionlab.course import write_course

    out = tmp_path / "class"
    write_course(out)
    assert (out / "notebooks").is_dir() and (out / "docs").is_dir()
    bad = _outside_citations(out)
    assert not bad, f"{len(bad)} citations leave the course folder:\n" + "\n".join(bad)
