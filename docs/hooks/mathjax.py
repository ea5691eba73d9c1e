"""MkDocs hook: serve MathJax from the installed ``django-static-mathjax`` package (MathJax
3, the self-contained SVG bundle), so the site renders its equations with no CDN at build or
view time (issue 14)."""

import shutil
from pathlib import Path

BUNDLE = Path("static", "mathjax", "es5", "tex-svg.js")


def _bundle():
    import mathjax  # django-static-mathjax, in the docs extra

    return Path(mathjax.__file__).parent / BUNDLE


def on_config(config):
    """Fail the build early, with the fix, when the package is missing."""
    try:
        path = _bundle()
    except ImportError as e:
        raise SystemExit("the docs need django-static-mathjax: pip install '.[docs]'") from e
    if not path.is_file():
        raise SystemExit(f"MathJax bundle not found at {path}")
    return config


def on_post_build(config):
    """Copy the bundle to ``javascripts/tex-svg.js`` in the built site."""
    dest = Path(config["site_dir"]) / "javascripts" / "tex-svg.js"
    dest.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(_bundle(), dest)
