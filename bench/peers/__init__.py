"""Peers of flatpush, run side by side with it by ``bench/compare.py`` (not part of the library).

* :mod:`bench.peers.direct`: direct multiple shooting of the full minimum-time problem
  (CasADi + IPOPT), what a rockit or sliding_pack user would write;
* :mod:`bench.peers.toppra_peer`: toppra for step 2, on the planner's step-1 path;
* :mod:`bench.peers.slsqp_peer`: scipy's SLSQP for step 1, the stand-in for the paper's fmincon;
* :mod:`bench.peers.check`: an independent check of sampled trajectories.
"""
