"""The public API re-exported by ``sa_arm``: every name resolves, and discovery lists them."""

from __future__ import annotations

import sa_arm


def test_every_exported_name_resolves_and_dir_lists_the_lazy_ones() -> None:
    listed = dir(sa_arm)
    for name in sa_arm.__all__:
        assert getattr(sa_arm, name) is not None, name
        assert name in listed, name
    assert {"ArmWorld", "evaluate", "EpisodeFile"} <= set(listed)
