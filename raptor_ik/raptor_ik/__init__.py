"""Forward kinematics, Jacobians and inverse-kinematics solvers for rate teleoperation, and the dls_ik node."""
