"""The public API re-exported by ``sa_arm``: every name resolves, and discovery lists them."""

from __future__ import annotations

import sa_arm


def test_every_exported_name_resolves_and_dir_lists_the_lazy_ones() -> None:
    listed = dir(sa_arm)
    for name in sa_arm.__all__:
        assert getattr(sa_arm, name) is not None, name
        assert name in listed, name
    assert {"ArmWorld", "evaluate", "EpisodeFile"} <= set(listed)


def test_re_exported_functions_are_the_functions_not_modules() -> None:
    """``from sa_arm import TransferConfig, transfer`` (the README's form) gives the function:
    no re-exported name may be shadowed by a submodule of the same name."""
    import importlib
    import inspect
    import pkgutil

    submodules = {m.name for m in pkgutil.iter_modules(sa_arm.__path__)}
    assert not submodules & set(sa_arm._LAZY), "a lazy name collides with a submodule"
    from sa_arm import AggregateConfig, TransferConfig, aggregate, transfer

    for module in ("sa_arm.transfer_eval", "sa_arm.aggregation", "sa_arm.cli", "sa_arm.report"):
        importlib.import_module(module)  # importing the submodules does not shadow them either
    for fn in (transfer, aggregate, sa_arm.transfer, sa_arm.aggregate, sa_arm.evaluate):
        assert inspect.isfunction(fn), fn
    assert inspect.isclass(TransferConfig) and inspect.isclass(AggregateConfig)


def test_every_exported_name_has_its_own_docstring() -> None:
    """``help(sa_arm.NAME)`` documents each re-exported name: a docstring of the object itself
    (a class's, not one inherited from ``object``; ``transfer`` had none)."""
    import inspect

    bare = []
    for name in sa_arm.__all__:
        if name == "__version__":
            continue
        obj = getattr(sa_arm, name)
        own = obj.__dict__.get("__doc__") if inspect.isclass(obj) else obj.__doc__
        if not (own and own.strip()):
            bare.append(name)
    assert not bare, f"no docstring: {bare}"
