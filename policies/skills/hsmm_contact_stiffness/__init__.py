"""HSMM-GMR with contact-probability stiffness: seed 003's skill policy, shared by the lever-handle Door (sec.
IV-A) and the Button (sec. IV-B).

Seed 003: M. Racca, J. Pajarinen, A. Montebelli and V. Kyrki, "Learning In-Contact Control Strategies from
Demonstration", IEEE/RSJ International Conference on Intelligent Robots and Systems (IROS), 2016, pp. 688-695,
doi:10.1109/IROS.2016.7759127 (KUKA LWR 4+, ATI Mini45, 100 Hz; ``shared/seeds/003_baf9d32b34c32c5e.txt``; the
seed file gives the title only, the rest is the published record as we know it). An HSMM over
``z = [x, xdot, q, qdot, f]`` of simultaneous pose and force demonstrations (eqs. 1-5), the belief on the pose
(eqs. 6-8), GMR of twist and force on the belief (eqs. 9-11), a commanded pose by integration (eqs. 12-13), and a
Cartesian impedance with a feed-forward force (eq. 14) whose stiffness follows each state's contact probability
(eqs. 15-20).

Modules: :mod:`.data` (episodes -> observation sequences), :mod:`.fit` (HSMM, contact mixture, BIC),
:mod:`.policy` (:class:`~.policy.HSMMSkillPolicy`), :mod:`.reproduction` (Tables I-II's RMSE rows and Figs. 4-8's
plots). The task packages ``policies.tasks.door.lever_handle`` and ``policies.tasks.button`` register the policies.
"""
