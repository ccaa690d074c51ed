"""The paper's part: affine cameras and 3-D points by factorization (Tan, Kawabata & Ishikawa).

- :mod:`~mvfactor.affine.measurement` -- the measurement matrix W(t), 2F x P (Eq. 1),
  centred (Eq. 2), and the stacked W, 2F x PT (Eq. 4).
- :mod:`~mvfactor.affine.factorization` -- Algorithm S (W = M S, Eq. 5) and Algorithm R
  (W(t) = M S(t), Eq. 3), by the SVD.
- :mod:`~mvfactor.affine.metric` -- the metric upgrade (orthonormal camera rows, Eq. 6-7).
- :mod:`~mvfactor.affine.robust` -- Algorithm S with gaps, confidence and gross errors.
- :mod:`~mvfactor.affine.overlap` -- rigs where no point is seen by every camera.
- :mod:`~mvfactor.affine.alignment` -- similarity transforms (Procrustes), to align results.
- :mod:`~mvfactor.affine.stage` -- the stage of :func:`mvfactor.reconstruct`: tracks in,
  a :class:`~mvfactor.result.Reconstruction` of affine cameras out.
"""
