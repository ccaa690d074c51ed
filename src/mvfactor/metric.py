"""Moved to :mod:`mvfactor.affine.metric` (the paper's affine core); this path still works.

``mvfactor.metric`` is that very module (one object, so its names, private ones included,
and patches of them are shared).
"""

import sys

from mvfactor.affine import metric as _moved

sys.modules[__name__] = _moved
