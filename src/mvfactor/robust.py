"""Moved to :mod:`mvfactor.affine.robust` (the paper's affine core); this path still works.

``mvfactor.robust`` is that very module (one object, so its names, private ones included,
and patches of them are shared).
"""

import sys

from mvfactor.affine import robust as _moved

sys.modules[__name__] = _moved
