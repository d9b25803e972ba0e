"""The geometric path: one problem (:class:`.problem.GeometricProblem`) with its footprint
and constraint rows, solved for the shortest path by IPOPT (:mod:`.problem`) or by
sequential convex programs (:mod:`.shortest`)."""
