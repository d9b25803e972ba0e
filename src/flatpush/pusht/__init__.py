"""Push-T (``gym-pusht``) solved from the model: a T-shaped slider pushed by a holonomic disk.

The environment is the paper's model in pixels: a quasi-static slider with an ellipsoidal
limit surface and a frictionless point contact (:mod:`flatpush.pusht.tee` lists the facts
it rests on). :mod:`~flatpush.pusht.pushes` gives the slider's motion while a face is pushed
at a fixed contact offset, :mod:`~flatpush.pusht.planner` chains such pushes over the T's
faces into a pose-to-pose plan, and :mod:`~flatpush.pusht.episode` runs the plan in the
environment at its 10 Hz: it aims every push from the pose observed at that step, sends
targets that make up for the agent's PD lag, and plans again where the block strays.
:mod:`~flatpush.pusht.check` compares the model with the environment step by step, and
:mod:`~flatpush.pusht.runner` runs seeds and writes the outputs of ``flatpush pusht``. The
environment itself is the optional ``pusht`` extra.
"""
