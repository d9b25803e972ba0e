"""Path and timing together for minimum time: the joint stage (sequential sparse QPs,
:mod:`.stage`) and the IPOPT refinement (:mod:`.refine`)."""
