"""Optional dependencies, imported when first needed, with the pip extra that installs them.

mvfactor's core needs only NumPy and SciPy; Dask (the chunked backend, ``mvfactor[dask]``)
is imported by the code that needs it, through :func:`require_dask`, so that a missing
package is one clear line naming the extra, not a traceback.
"""

from __future__ import annotations

from typing import Any

from mvfactor.errors import InputError

__all__ = ["DASK_INSTALL", "require_dask"]

#: How to install Dask, as the messages say it.
DASK_INSTALL = 'install the Dask extra: pip install "mvfactor[dask]"'


def require_dask() -> Any:
    """Return the ``dask`` module with ``dask.array`` imported.

    Raises
    ------
    InputError
        When Dask is not installed (``pip install "mvfactor[dask]"``).

    """
    try:
        import dask
        import dask.array
    except ImportError:
        raise InputError(f"Chunked (Dask) tracks need Dask: {DASK_INSTALL}.") from None
    return dask
