"""The core: numpy only, knows no file format. Rotations, the compiled skeleton, forward
kinematics and the analytic Jacobian, the limb rule, mirroring left <-> right."""
