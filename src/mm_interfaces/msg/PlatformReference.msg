# One sample of a streamed reference trajectory for the mobile platform (a unicycle reference).
# The platform controller tracks the latest sample, propagating it with its feed-forward
# velocities between samples.

# Time at which the robot should be at this pose (zero: now), frame_id of the pose (odom).
std_msgs/Header header

# Reference pose p_r = (x_r, y_r, theta_r) of the point M between the driven wheels.
float64 x          # m
float64 y          # m
float64 theta      # rad

# Feed-forward velocities of the reference: v_r along theta_r and omega_r counter-clockwise.
float64 v          # m/s
float64 omega      # rad/s
# Time derivative of v_r (used by laws whose surface depends on v_r); 0 if unknown.
float64 v_dot      # m/s^2
