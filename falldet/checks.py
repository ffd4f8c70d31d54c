"""One validation style for every config dataclass: a :class:`Checked` config checks its own values.

A config subclasses :class:`Checked` and overrides :meth:`Checked.check`, raising
:class:`~falldet.errors.ConfigError` with a message that names the setting (``dataset.n_per_fault must be >= 1,
got 0``). The check runs when the config is built (``__post_init__``: ``OmegaConf.to_object`` in the CLI, or a
caller's constructor), and :func:`check_all` runs it again over a whole config tree, nested configs first, at the
entry points that take a config a caller may have edited since (simulate, generate a data set, ...).
"""

from __future__ import annotations

import dataclasses
from typing import Any


class Checked:
    """Base of the config dataclasses: ``check()`` at construction and from :func:`check_all`."""

    def __post_init__(self) -> None:
        self.check()

    def check(self) -> None:
        """Raise ConfigError for a value that makes no sense; the base accepts everything."""


def check_all(*configs: Any) -> None:
    """Check each config and every config nested in it (depth first, so a parent's check sees checked parts)."""
    for config in configs:
        if dataclasses.is_dataclass(config) and not isinstance(config, type):
            check_all(*(getattr(config, field.name) for field in dataclasses.fields(config)))
        if isinstance(config, Checked):
            config.check()
