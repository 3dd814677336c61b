"""railcore: what every railcosim package shares and nothing else -- the strict configuration machinery, the
optional compiled-path switch and the frame conventions. It imports no other railcosim package
(``tests/test_import_flow.py`` checks the whole import flow).

* :mod:`railcore.strict` -- ``ConfigError``, ``param``, ``from_mapping``, ``load_toml``, ``to_mapping``,
  ``check_finite_array``, ``read_numeric_csv``: TOML tables -> frozen dataclasses, strict user-input checks.
  The names are re-exported here (``from railcore import ConfigError``).
* :mod:`railcore.numba_opt` -- ``AVAILABLE``, ``numba``, ``njit``: the optional numba accelerator and its
  ``RAILCOSIM_NUMBA=0`` switch (import it explicitly; this package import does not load numba).
* :mod:`railcore.frames` -- the names and axes of the frames W, T, R, S, C used in every array name.
"""

from railcore.strict import (
    ConfigError,
    check_finite_array,
    from_mapping,
    load_toml,
    param,
    read_numeric_csv,
    to_mapping,
)

__all__ = ["ConfigError", "param", "from_mapping", "load_toml", "to_mapping", "check_finite_array",
           "read_numeric_csv"]
