"""Moved to :mod:`mvfactor.affine.alignment` (the paper's affine core); this path still works.

``mvfactor.alignment`` is that very module (one object, so its names, private ones included,
and patches of them are shared).
"""

import sys

from mvfactor.affine import alignment as _moved

sys.modules[__name__] = _moved
