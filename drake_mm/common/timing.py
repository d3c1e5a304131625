"""When the sampled blocks sample, relative to the plant's step.

The robot's MultibodyPlant is discrete: its state x_n is updated to x_{n+1} by a
periodic event at t_n.  The loop's sampled blocks (the kinematic controller, the range
sensor, the path reference) are discrete too, and read the plant.  Drake computes all
the discrete updates of one instant from the same context, so a block sampled at t_n
itself would read x_n, the state *before* the plant's step there.  The loop's blocks
sample :data:`SAMPLE_OFFSET` seconds later instead: they read x_{n+1}, the state just
after the plant's step at t_n, as they did when the plant's outputs were sampled by an
unrestricted update (``use_sampled_output_ports``, Drake's default, which costs a copy of
the whole diagram's state and the invalidation of every cache at every plant step; the
robot's plant computes its outputs from its state instead, see
:func:`drake_mm.robot.subsystem.make_robot`).

The offset splits the continuous states' integration step at a sample into two (of
:data:`SAMPLE_OFFSET` and h - :data:`SAMPLE_OFFSET`), the first with the command of the
previous sample: a change of order SAMPLE_OFFSET / h = 1e-6 of one step's increment.
"""

#: s between the plant's step at t_n and the samples of the loop's sampled blocks (ours).
SAMPLE_OFFSET = 1e-9
