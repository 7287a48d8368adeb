# Diagnostic state of one sliding-mode controller for one control step.
# Modelled on control_msgs/JointTrajectoryControllerState: one entry per controlled axis in
# every per-axis array, in the order of axis_names.

# Stamp of the state input this step was computed from (sim time under use_sim_time).
std_msgs/Header header

# Name of the active control-law variant, e.g. "paper", "ntsm", "linear", "ctc", "smc",
# "kanayama".
string law

# Controlled axes: the arm's joint names, or for the platform the error components
# "x", "y", "theta" (the Kanayama error xe, ye, the of eq. (9) is expressed in the robot frame).
string[] axis_names

# Per axis: reference (q_d, or the reference pose x_r, y_r, th_r), feedback (q, or x, y, th),
# tracking error (arm: e = q - q_d; platform: xe, ye, the) and its time derivative.
float64[] reference
float64[] feedback
float64[] error
float64[] error_dot

# Sliding variable(s) of the law. The arm has one per joint (s_i); the platform's laws have
# their own surfaces (paper: s = the; smc: s1 = xe, s2 = the + atan(ky v_r ye)).
string[] sliding_names
float64[] sliding_variable

# Command sent: arm joint efforts (N m) or platform (v [m/s], omega [rad/s]); output_raw is
# the law's value before the limits were applied, saturated[i] is true where the limit acted.
string[] output_names
float64[] output
float64[] output_raw
bool[] saturated

# Status of this step.
uint8 STATUS_OK = 0
# The law is undefined at this state (e.g. the paper's platform law at xe = 0): a safe
# substitute command was sent.
uint8 STATUS_SINGULAR = 1
# No fresh state input within state_timeout: the documented safe output was sent.
uint8 STATUS_WATCHDOG = 2
# The state input was rejected (non-finite, wrong size, ...): the safe output was sent.
uint8 STATUS_INVALID_INPUT = 3
uint8 status
# Human-readable detail for a status other than STATUS_OK.
string message

# The tool in the world (the arm controller with a task-space reference: reference.type
# ee_circle or ee_hold, or a target on ~/ee_reference; empty arrays otherwise).
# task_frame: the frame of the target and of the tool's pose (odom).
# task_names: "x", "y", "z" [m], then "rx", "ry", "rz" [rad] where the orientation is tracked.
# task_reference: the target; task_feedback: the tool's measured pose (the joint states moved
# by the base's odometry); orientations as rotation vectors. task_error: feedback less target
# for the position, the rotation vector of R R_target^T (world axes) for the orientation.
string task_frame
string[] task_names
float64[] task_reference
float64[] task_feedback
float64[] task_error
# What the joint reference is doing about the target (see the README, "Tool in the world").
uint8 TASK_NONE = 0
uint8 TASK_TRACKING = 1
uint8 TASK_APPROACHING = 2
uint8 TASK_OUT_OF_REACH = 3
uint8 TASK_SINGULAR = 4
uint8 TASK_NO_BASE_POSE = 5
uint8 TASK_NO_TARGET = 6
uint8 TASK_NO_MODEL = 7
uint8 task_status
