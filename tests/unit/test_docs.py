"""The documentation site (issue 14): every public name documented, every case-file key in
the case-file reference, every example a tutorial page includes present, the site built
with ``mkdocs build --strict`` and looked at in a headless browser."""

import importlib
import inspect
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
PUBLIC = ["fduvlm", "fduvlm.cases", "fduvlm.openmdao", "fduvlm.casadi", "fduvlm.reference",
          "fduvlm.forcefree", "fduvlm.freewake", "fduvlm.analytic", "fduvlm.parameters",
          "fduvlm.io"]


def _public_objects():
    for m in PUBLIC:
        mod = importlib.import_module(m)
        names = getattr(mod, "__all__", None) or [
            n for n, v in vars(mod).items() if not n.startswith("_")
            and getattr(v, "__module__", "").startswith(m)
            and (inspect.isfunction(v) or inspect.isclass(v))]
        for n in names:
            obj = getattr(mod, n)
            if not (inspect.isfunction(obj) or inspect.isclass(obj)):
                continue
            yield f"{m}.{n}", obj
            if inspect.isclass(obj):
                for an, av in vars(obj).items():
                    if an.startswith("_"):
                        continue
                    f = av.fget if isinstance(av, property) else getattr(av, "__func__", av)
                    if inspect.isfunction(f):
                        yield f"{m}.{n}.{an}", f


def test_every_public_function_class_and_method_has_a_docstring():
    objs = list(_public_objects())
    assert len(objs) > 140  # the walk reaches the API (145 definitions in session 6)
    missing = [name for name, obj in objs if not (obj.__doc__ and obj.__doc__.strip())]
    assert not missing, missing


def test_every_case_file_key_is_in_the_case_file_reference():
    from fduvlm.cases import casefile

    doc = (ROOT / "docs" / "case_files.md").read_text()
    keys = set()
    for name, value in vars(casefile).items():
        if name.endswith("_KEYS"):
            for v in (value.values() if isinstance(value, dict) else [value]):
                keys |= set(v)
    assert len(keys) > 60
    missing = sorted(k for k in keys if f"`{k}`" not in doc and f"`[{k}]`" not in doc)
    assert not missing, f"case-file keys missing from docs/case_files.md: {missing}"


def test_tutorial_pages_include_scripts_that_exist():
    pages = sorted((ROOT / "docs" / "tutorials").glob("*.md"))
    assert len(pages) >= 6
    for p in pages:
        inc = re.findall(r'--8<-- "([^"]+)"', p.read_text())
        assert inc, f"{p.name} includes no example script"
        for path in inc:
            assert (ROOT / path).is_file(), (p.name, path)


def _built_site(tmp):
    pytest.importorskip("mkdocs", reason="the docs extra is not installed: "
                        "pip install '.[docs]' to build the site")
    pytest.importorskip("mkdocstrings")
    site = tmp / "site"
    r = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-d", str(site)],
                       cwd=ROOT, capture_output=True, text=True, timeout=600,
                       env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"})
    assert r.returncode == 0, r.stderr[-4000:]
    return site


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    return _built_site(tmp_path_factory.mktemp("docs"))


def test_site_builds_strict_with_api_reference(site):
    api = (site / "api" / "fduvlm" / "index.html").read_text()
    for name in ("solve_case", "Results", "Plunge", "RotorBlade", "FduvlmInputError"):
        assert 'id="fduvlm.' in api and name in api, name
    theory = (site / "theory" / "index.html").read_text()
    assert "(2.1)" in theory and "(15.5)" in theory


def _browser():
    for b in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(b):
            return b
    return None


def test_site_renders_in_a_headless_browser(site, tmp_path):
    b = _browser()
    if b is None:
        pytest.skip("no chromium on this machine (.ci/run installs Debian's chromium)")
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    for page, title in (("index.html", "fduvlm"),
                        ("tutorials/wakes/index.html", "Free and force-free wakes - fduvlm")):
        url = (site / page).as_uri()
        dom = subprocess.run([b, *flags, "--dump-dom", url], capture_output=True, text=True,
                             timeout=120).stdout
        assert f"<title>{title}</title>" in dom, dom[:500]
        assert dom.count("md-nav__link") > 10  # the navigation is there
        shot = tmp_path / (page.replace("/", "_") + ".png")
        subprocess.run([b, *flags, "--window-size=1280,900", f"--screenshot={shot}", url],
                       capture_output=True, timeout=120)
        import matplotlib.image as mpimg

        img = mpimg.imread(shot)
        assert img.shape[:2] == (900, 1280)
        assert float(np.std(img[..., :3])) > 0.05  # text and colour, not a blank page
    imgs = re.findall(r'<img[^>]*src="([^"]+)"', dom)
    assert imgs, "the tutorial page shows no figure"
    for src in imgs:
        assert (site / "tutorials" / "wakes" / src).resolve().is_file(), src
    # the theory's equations typeset by the MathJax the site serves itself (no CDN): the
    # browser runs the page's scripts, and each display equation becomes an SVG container
    assert (site / "javascripts" / "tex-svg.js").is_file()
    html = (site / "theory" / "index.html").read_text()
    assert "cdn" not in " ".join(re.findall(r'<script[^>]*src="([^"]+)"', html)).lower()
    dom = subprocess.run([b, *flags, "--virtual-time-budget=10000", "--dump-dom",
                          (site / "theory" / "index.html").as_uri()],
                         capture_output=True, text=True, timeout=120).stdout
    rendered = re.findall(r'<mjx-container[^>]*jax="SVG"[^>]*display="true"', dom)
    assert len(rendered) >= 7, dom.count("arithmatex")
    assert '<g data-mml-node="merror"' not in dom  # no TeX error drawn in red
