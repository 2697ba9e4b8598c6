"""The collapse of the fakir planes' theta1 onto D d_g / Delta^2, and the critical thickness.

Entry points:
- ``gls.collapse_summary_gls``, ``gls.collapse_gls``, ``gls.stack_inputs``: the reported collapse;
- ``weighted_line.collapse_points``, ``weighted_line.collapse_summary``: the paper's weighted line;
- ``critical.critical_height``, ``critical.crossover_thickness``: eqs. (5) and (6);
- ``influence.leave_one_plane_out``: each plane's leave-one-out change of the slope.
"""
