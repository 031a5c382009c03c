"""A mixture of PD systems with a haptic force profile: seed 001's skill (Kormushev, Calinon and Caldwell, "Imitation
learning of positional and force skills demonstrated via kinesthetic teaching and haptic input", Advanced Robotics
25(5), 2011, doi:10.1163/016918611X558261), shared by the two tasks that reproduce it: Iron-v0
(:mod:`policies.tasks.iron`) and the push-bar Door-v0 (:mod:`policies.tasks.door.push_bar`).

* :mod:`.data`: the two teacher datasets -> arrays (phase-1 TCP positions, phase-2 haptic forces, the constant tool
  orientation);
* :mod:`.fit`: the positional profile (eqs. 1-4) from phase 1 and the force profile (eq. 6) from phase 2 on the same
  canonical phase, with the envelope of eq. 7;
* :mod:`.policy`: the controller of eqs. 8-9 in the env's impedance mode, with or without the force profile ``F^F``
  (the paper's two variants).
"""
