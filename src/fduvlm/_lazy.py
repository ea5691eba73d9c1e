"""Names of a package loaded on first use (PEP 562), so that importing the package imports
nothing heavy (no JAX for ``fduvlm --help`` or the example list)."""

from importlib import import_module


def lazy_names(package: str, names: dict, namespace: dict):
    """``(__getattr__, __dir__)`` for ``package`` whose public ``names`` map to submodules
    (``{"solve": "api"}``, or ``"module:attribute"`` where the public name differs); a
    loaded value is stored in ``namespace`` (the package's globals) so that it is looked up
    once."""

    def __getattr__(name):
        mod = names.get(name)
        if mod is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        mod, _, attr = mod.partition(":")
        value = getattr(import_module(f".{mod}", package), attr or name)
        namespace[name] = value
        return value

    def __dir__():
        return sorted(set(namespace) | set(names) | set(namespace.get("__all__", ())))

    return __getattr__, __dir__
