//! Condensed prediction matrices of the jerk-controlled and tilt-mode models over the MPC horizon (MATH.md section 6).
