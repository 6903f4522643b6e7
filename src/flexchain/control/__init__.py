"""Control design on the linear model and closed-loop runs (SI units).

:mod:`~flexchain.control.shaping` (ZV, ZVD, EI input shapers for rest-to-rest moves),
:mod:`~flexchain.control.lqr` (LQR with a Kalman observer on the modally reduced model, as a
discrete-time controller), :mod:`~flexchain.control.pcontrol` (python-control conversion) and
:mod:`~flexchain.control.closed_loop` (the same controller run on the nonlinear model and in
MuJoCo).
"""
