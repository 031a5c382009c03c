"""Seed 000 sec. 4.2's peg-in-hole skill: GMM over (torque, angular velocity), four-phase execution, controllers A-D.

* :mod:`.data`: the recorded insertions as (M, omega) arrays (sec. 4.2.1);
* :mod:`.fit`: the GMM with K by BIC (sec. 4.2.2);
* :mod:`.policy`: the execution and the torque controllers (sec. 4.2.3, eq. 12, gamma(alpha));
* :mod:`.experiments`: Tables 2 and 3 and Fig. 15;
* :mod:`.card`: the registered policies ``peg_in_hole/A`` ... ``peg_in_hole/D`` (one fitted GMM, the controller
  differs), the experiments ``peg_table2`` and ``peg_table3``, metrics and RL settings.
"""
