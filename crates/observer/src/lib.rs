//! State estimation: posture, odometry, tilt and slope, delay compensation, partial feedback, backlash dead band (MATH.md section 10).
