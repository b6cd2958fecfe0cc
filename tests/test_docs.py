"""The documentation site: a strict build succeeds, writes nothing into the source tree, and its
generated pages say what the code says (controllers, CLI, API); a broken link or an example that
raises fails the build."""

from __future__ import annotations

import argparse
import html
import importlib
import inspect
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "docs" / "_scripts"))
from public_api import PUBLIC_MODULES, public_names  # noqa: E402

pytest.importorskip("mkdocs")
pytest.importorskip("mkdocstrings")
pytest.importorskip("markdown_exec")


def _env() -> dict:
    env = dict(
        os.environ,
        PYTHONPATH=str(ROOT),
        PYTHONDONTWRITEBYTECODE="1",
        MPLBACKEND="Agg",
        DISABLE_MKDOCS_2_WARNING="true",
        NO_MKDOCS_2_WARNING="1",
    )
    return env


def _build(config: Path, site: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(config), "-d", str(site)],
        cwd=ROOT,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=900,
    )


def _tree() -> dict[str, tuple[int, int]]:
    """Every file of the source tree (not .git, not byte code) with its size and mtime."""
    out = {}
    for path in ROOT.rglob("*"):
        rel = path.relative_to(ROOT)
        if (
            path.is_file()
            and rel.parts[0] != ".git"
            and "__pycache__" not in rel.parts
            and rel.parts[0] not in (".pytest_cache", ".hypothesis", ".ruff_cache")
        ):
            st = path.stat()
            out[rel.as_posix()] = (st.st_size, st.st_mtime_ns)
    return out


def _text(page: Path) -> str:
    """The visible text of a built page's article."""
    s = page.read_text(encoding="utf-8")
    s = s[s.find("<article") : s.find("</article>")]
    return html.unescape(re.sub(r"<[^>]+>", "", s))


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    before = _tree()
    proc = _build(ROOT / "mkdocs.yml", site)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-6000:]
    assert _tree() == before, "the docs build wrote into the source tree"
    return site


def test_strict_build_succeeds_and_has_every_section(site):
    for page in [
        "index.html",
        "getting-started.html",
        "paper/simulation.html",
        "paper/claims-at-scale.html",
        "gallery/index.html",
        "reference/cli.html",
        "reference/api/index.html",
        "guides/own-controller.html",
    ]:
        assert (site / page).is_file(), page
    # the paper and gallery figures are drawn by the build (inline SVG), not pasted PNGs
    for page in ["paper/simulation.html", "paper/claims-at-scale.html", "gallery/index.html", "controllers/index.html"]:
        text = (site / page).read_text(encoding="utf-8")
        article = text[text.find("<article") : text.find("</article>")]
        assert "<svg" in article and not re.search(r"<img[^>]*\.png", article), page
    assert "data:image/gif;base64," in (site / "gallery" / "index.html").read_text(encoding="utf-8")


def test_every_controller_has_a_page_that_agrees_with_the_code(site):
    import pvtol
    from pvtol.analysis import margin

    for name in pvtol.controllers.available():
        text = _text(site / "controllers" / f"{name}.html")
        cls = pvtol.controllers.REGISTRY[name]
        assert cls.__name__ in text and repr(pvtol.controllers.make(name))[:60] in text
        try:
            m = margin.stability_interval(name)
            assert f"{m.eps_max:.4g})" in text, name
        except pvtol.PvtolInputError as exc:  # dynamic: the same engine on the extended closed loop
            assert str(exc) in text and "affine_interval" in text and "ε ∈ (" in text
        if name == "hauser":  # (s + 1)⁴ (s⁴ + 4(1 − ε) s³ + (6 − ε) s² + 4 s + 1): Hurwitz iff ε < 0.8
            assert "ε ∈ (−∞, 0.8)" in text
        assert "nominal" in text and "thrust[0,4]" in text
        first = next(line.strip() for line in sys.modules[cls.__module__].__doc__.splitlines() if line.strip())
        assert html.unescape(first) in text, name


def test_the_cli_reference_lists_every_command_and_option_of_the_parsers(site):
    from pvtol.cli.main import COMMANDS, build_parser

    text = _text(site / "reference" / "cli.html")
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert set(sub.choices) == set(COMMANDS)
    for name, parser in sub.choices.items():
        assert f"pvtol {name}" in text
        for action in parser._actions:
            for opt in action.option_strings:
                assert opt in text, (name, opt)
            if action.help and len(action.help) > 20:
                assert " ".join(action.help.split())[:20] in " ".join(text.split()), (name, action.dest)


def test_the_api_reference_documents_every_public_name(site):
    import pvtol

    ids = set()
    for page in (site / "reference" / "api").rglob("*.html"):
        ids |= set(re.findall(r'id="([^"]+)"', page.read_text(encoding="utf-8")))
    for module in PUBLIC_MODULES:
        mod = importlib.import_module(module)
        for name in public_names(module):
            if inspect.ismodule(getattr(mod, name)):  # pvtol.integrators.kernel: a module, not a name to render
                continue
            home = getattr(getattr(mod, name), "__module__", module)  # a name shadowing its submodule: its own path
            assert f"{module}.{name}" in ids or f"{home}.{name}" in ids, f"{module}.{name}"
    index = _text(site / "reference" / "api" / "index.html")
    for name in pvtol.__all__:
        assert f"pvtol.{name}" in index


def _internal_links(page: Path) -> list[str]:
    """The href and src targets of a built page that point into the site (not to another host, not a
    mail address, not only an anchor on the page itself)."""
    text = page.read_text(encoding="utf-8")
    targets = re.findall(r'(?:href|src)="([^"]*)"', text)
    return [html.unescape(t) for t in targets if t and not re.match(r"[a-z][a-z0-9+.-]*:", t) and not t.startswith("#")]


def test_the_site_works_opened_from_disk_every_internal_link_names_a_file_that_exists(site):
    """use_directory_urls: false with mkdocs-material's offline plugin: a link opened from file:// names
    a file (a link to a folder would show a folder listing), and that file is in the site. 404.html is
    the page a web server shows for a missing address (its links are absolute, from the server's root);
    opened from disk no page leads to it."""
    pages = sorted(p for p in site.rglob("*.html") if p.relative_to(site).as_posix() != "404.html")
    assert len(pages) > 30
    checked = 0
    for page in pages:
        for link in _internal_links(page):
            target = link.split("#")[0].split("?")[0]
            if not target:
                continue
            assert not target.endswith("/"), f"{page.relative_to(site)}: a link to a folder: {link}"
            resolved = (page.parent / target).resolve()
            assert resolved.is_relative_to(site.resolve()) and resolved.is_file(), (
                f"{page.relative_to(site)}: {link} is not a file of the site"
            )
            checked += 1
    assert checked > 1000
    # the offline plugin's search: the index is a script the page loads, not a file fetched by a request
    assert (site / "search" / "search_index.js").is_file()


def test_the_model_and_law_page_renders_its_equations_with_katex_from_the_site(site):
    page = site / "paper" / "model-and-law.html"
    text = page.read_text(encoding="utf-8")
    article = text[text.find("<article") : text.find("</article>")]
    # pymdownx.arithmatex's markup: display equations (the model, the law) and inline math
    displays = re.findall(r'<div class="arithmatex">(.*?)</div>', article, re.S)
    assert len(displays) >= 4 and len(re.findall(r'<span class="arithmatex">', article)) >= 20
    model = html.unescape(next(d for d in displays if r"\tag{1}" in d))
    for term in (r"\ddot x", r"\varepsilon \cos\theta\, u_2", r"\ddot\theta &= u_2"):
        assert term in model, term
    law = html.unescape(next(d for d in displays if "(17)" in d))
    assert r"\frac{g + r_2}{\cos\theta}" in law and r"\cos^2\theta - 2 \tan\theta\, \dot\theta^2" in law
    # the page loads KaTeX, its auto-render and the site's call of it from the site's own files, and the
    # stylesheet's fonts are there too
    scripts = re.findall(r'<script src="([^"]+)"', text)
    for name in ("katex.min.js", "auto-render.min.js", "katex-render.js"):
        src = next(s for s in scripts if s.split("?")[0].endswith(name))
        assert "://" not in src and (page.parent / src.split("?")[0]).is_file(), src
    css = site / "javascripts" / "katex" / "katex.min.css"
    fonts = re.findall(r"url\((fonts/[^)]+\.woff2)\)", css.read_text(encoding="utf-8"))
    assert fonts and all((css.parent / f).is_file() for f in fonts)
    assert "renderMathInElement" in (site / "javascripts" / "katex-render.js").read_text(encoding="utf-8")


def test_no_page_or_notebook_names_a_private_module_of_pvtol():
    """Users learn the public API: a docs page or a notebook that names `pvtol._something` teaches a name
    that may change without notice. The About pages (docs/about/) describe the design to the people who
    work on pvtol, internals included, and are not checked."""
    sources = [p for p in sorted((ROOT / "docs").rglob("*.md")) if "about" not in p.relative_to(ROOT / "docs").parts]
    sources += sorted((ROOT / "examples").glob("*.ipynb"))
    assert any(p.suffix == ".ipynb" for p in sources)
    private = re.compile(r"\bpvtol(?:\.[a-z][a-z0-9_]*)*\._[a-z][a-z0-9_]*")
    found = [
        f"{p.relative_to(ROOT)}: {m.group(0)}" for p in sources for m in private.finditer(p.read_text(encoding="utf-8"))
    ]
    assert found == []
    assert private.search("from pvtol._nbtypes import LAW_SIG") and private.search("pvtol.controllers._extension")
    assert not private.search("pvtol.controllers.LAW_SIG")


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[a page that is not there](missing.md)", "missing.md"),
        ("[a name that is not there][pvtol.no_such_name]", "pvtol.no_such_name"),
        ('```python exec="on"\nraise ValueError("from the example")\n```', "from the example"),
    ],
    ids=["broken link", "missing reference", "example that raises"],
)
def test_a_broken_link_a_missing_reference_or_an_example_that_raises_fails_the_strict_build(tmp_path, text, needle):
    """The site's own settings (validation, strict, autorefs, markdown-exec) on a one-page site; the
    same page without the fault builds."""
    docs = tmp_path / "docs"
    docs.mkdir()
    config = tmp_path / "mkdocs.yml"
    config.write_text(
        f"INHERIT: {ROOT / 'mkdocs.yml'}\ndocs_dir: {docs}\nnav: [index.md]\n"
        "plugins: [search, autorefs, markdown-exec]\n"
    )
    (docs / "index.md").write_text("# fine\n\nNothing wrong here.\n")
    assert _build(config, tmp_path / "ok").returncode == 0
    (docs / "index.md").write_text(f"# faulty\n\n{text}\n")
    proc = _build(config, tmp_path / "site")
    assert proc.returncode != 0 and needle in proc.stdout + proc.stderr, proc.stderr[-3000:]


def test_the_readme_links_into_the_docs_sources_and_every_link_resolves():
    """The site is not hosted: the README links to docs/*.md (relative links that work on a code host)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)\)", readme)
    assert len([link for link in links if link.startswith("docs/") and link.endswith(".md")]) >= 15
    for link in links:
        assert "://" not in link and (ROOT / link).is_file(), link
    nav = (ROOT / "mkdocs.yml").read_text(encoding="utf-8")
    for page in sorted((ROOT / "docs").rglob("*.md")):  # every hand-written page is in the site's navigation
        rel = page.relative_to(ROOT / "docs").as_posix()
        assert rel in nav or (rel == "controllers/index.md" and "controllers/" in nav), page  # its folder's SUMMARY
