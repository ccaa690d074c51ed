"""Moved to :mod:`mvfactor.affine.overlap` (the paper's affine core); this path still works.

``mvfactor.overlap`` and its submodules are those very modules (one object each).
"""

import sys

from mvfactor.affine import overlap as _moved
from mvfactor.affine.overlap import start as _start
from mvfactor.affine.overlap import visibility as _visibility

sys.modules[__name__] = _moved
sys.modules[__name__ + ".start"] = _start
sys.modules[__name__ + ".visibility"] = _visibility
