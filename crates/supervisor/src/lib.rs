//! Mode state machine, impact estimator and unified impact-time search (MATH.md sections 8 and 9).
