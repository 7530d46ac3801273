"""The run configuration: typed, frozen dataclasses loaded from TOML (unknown keys and bad
values raise), the arrays of tables, and the generated reference (``docs/config.md``).

May import: ``latcosim.controllers`` and every part below it.
"""

from latcosim.config.run_config import Config

__all__ = ["Config"]
