"""Forward kinematics, Jacobians, inverse-kinematics solvers for rate teleop, the dls_ik node."""
