"""The core is pure physics (issue 13): no module of ``fduvlm.core`` imports an adapter
(OpenMDAO, casadi, the CLI, plotting or VTK), not even inside a function; and each OpenMDAO
stage takes its physics from the core module of its own name."""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "fduvlm"
ADAPTERS = ("openmdao", "casadi", "matplotlib", "meshio", "fduvlm.cli", "fduvlm.openmdao",
            "fduvlm.casadi", "fduvlm.io", "fduvlm.api")


def imported_modules(path):
    """Absolute names of every module ``path`` imports (relative imports resolved)."""
    package = "fduvlm." + ".".join(path.relative_to(SRC).with_suffix("").parts[:-1])
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rstrip(".").split(".")
                base = base[:len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def test_core_imports_no_adapter():
    files = sorted((SRC / "core").glob("*.py"))
    assert len(files) > 20
    bad = {p.name: sorted(m for m in imported_modules(p)
                          if any(m == a or m.startswith(a + ".") for a in ADAPTERS))
           for p in files}
    assert not any(bad.values()), {k: v for k, v in bad.items() if v}
    # the check sees what it must: an adapter module does import them
    assert "openmdao" in {m.split(".")[0] for m in imported_modules(SRC / "openmdao" / "group.py")}


def test_each_openmdao_stage_wraps_the_core_module_of_its_name():
    for stage in ("bound_mesh", "wake_geometry", "influence", "loads"):
        mods = imported_modules(SRC / "openmdao" / f"{stage}.py")
        assert f"fduvlm.core.{stage}" in mods or any(
            m.startswith(f"fduvlm.core.{stage}.") for m in mods), (stage, sorted(mods))


# studies of the core's own internals (its cost and its spectral properties), which
# measure core functions no user calls; every other example uses the public API only
CORE_STUDIES = {"cost_study.py", "free_wake_spectral.py", "spectral_equivalence.py",
                "verification_plunge.py"}


def test_examples_use_only_the_public_api():
    import fduvlm

    examples = sorted((SRC.parents[1] / "examples").glob("*.py"))
    assert len(examples) >= 10
    for path in examples:
        mods = {m for m in imported_modules_of(path) if m.startswith("fduvlm")}
        private = {m for m in mods if m.startswith("fduvlm.core") or "._" in m}
        if path.name in CORE_STUDIES:
            continue
        assert not private, (path.name, sorted(private))
    # and every name the curated top level lists resolves
    for name in fduvlm.__all__:
        assert getattr(fduvlm, name) is not None, name


def imported_modules_of(path):
    """Absolute module names a script imports (no package: no relative imports)."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out
