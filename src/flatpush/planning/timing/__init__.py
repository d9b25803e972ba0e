"""The time-optimal parametrisation of a path: the reachability recursion, the optimal
timing, its check between the nodes and the grids the planner times on."""
