# robot.yaml: one physical UR5 cell for `bt-gasket run TREE --backend ur5 --robot robot.yaml`.
# Every field is optional except robot_ip (a dry run needs none). Units: metres, seconds,
# newtons, radians. The values below are the defaults unless marked otherwise.
# See docs/ur5.md for how to measure each one.

# The controller's address (the authors' cell used 172.22.22.2). Remote control must be on.
robot_ip: 192.168.1.102           # example value; no default

# The arm's kinematic model (Universal Robots' DH table): ur5 (CB3) or ur5e. Every target is
# solved for joints with it before it is sent (reach, joint limits, singularity, collision).
arm: ur5

# Where the world frame lies in the robot's base frame. The world frame is what perception and
# the trees use: origin on the table surface, z up. x, y, z: the world origin in base
# coordinates (m); yaw: the world x axis's angle in the base frame (rad).
# If you calibrate the camera from points touched with the tool (base-frame x, y), the world
# x, y are base x, y: set x: 0, y: 0, yaw: 0, and z: the table surface's base z.
world_in_base:
  x: 0.0
  y: 0.42
  z: -0.018                       # the authors' table was 18 mm below the base
  yaw: 0.0

# Flange to TCP: x, y, z (m) and a rotation vector (rad). The TCP is the centre of the lower
# edge of the closed jaw tips (see bt_gasket/backends/base.py). Sent with setTcp on connect.
# 0.17 m: a Robotiq 2F-85 on its coupling; the twin's reachable area assumes the same.
tcp_offset: [0.0, 0.0, 0.17, 0.0, 0.0, 0.0]

# Payload (gripper and fingers) for setPayload: mass (kg) and centre of gravity from the
# flange (m). Wrong values make force mode and the force readings drift.
payload_kg: 1.0
payload_cog: [0.0, 0.0, 0.06]

# Home joints (rad, base to wrist 3), reached with moveJ: a pose that keeps the arm and gripper
# out of the overhead camera's view. Default: the TCP at world (0.25, -0.40, 0.30) pointing
# down, beside the base (the twin's home). (The authors' experiment joints, [-1.0758, -1.5193,
# -1.6563, -1.5371, 1.5727, 0.4934], put the TCP 0.46 m behind the base in this cell's frames.)
# A Home from below 8 cm first lifts the tool straight up, then moves the joints.
home_joints: [0.5301, -0.9474, -1.9362, -1.8288, 1.5708, -1.0407]

# The angle of the jaws' closing axis from the tool x axis (rad), so that a Pose's yaw is the
# direction the jaws close along, as on the twin.
yaw_offset: 0.0
# The jaws are symmetric, so a target yaw and yaw + pi are the same grasp; targets are folded
# to within 90 degrees of this wrist angle (rad) to avoid winding the wrist.
neutral_yaw: 0.0

# Every commanded TCP target (moves, the lowest point a press may reach, slide paths) must lie
# in this box, in the world frame; anything outside is refused before the robot moves.
# The defaults are the twin's cell (world origin at the table centre, the robot's base at
# world (0, -0.42)); measure your own.
workspace:
  xmin: -0.50
  xmax: 0.50
  ymin: -0.45
  ymax: 0.35
  zmin: 0.0                       # the table surface: a press without contact stops here
  zmax: 0.45

# Caps: a motion asking for more is refused before anything is sent.
limits:
  max_speed: 0.5                  # m/s, moveL tool speed (person-free cell: half the UR5 rating)
  acceleration: 1.2               # m/s^2, used for every moveL and slide
  max_joint_speed: 1.05           # rad/s, moveJ (Home)
  joint_acceleration: 1.4         # rad/s^2
  max_force_n: 60.0               # N: press and slide forces; a measured force over it stops
  max_press_speed: 0.02           # m/s descent
  max_press_travel: 0.06          # m, a press's travel bound (and a slide's surface search)
  max_slide_speed: 0.1            # m/s
  position_tolerance: 0.002       # m: how close a move must end to its target
  joint_tolerance: 0.01           # rad: the same for Home
  # [min, max] rad per joint, base to wrist 3, tighter than the arm's own +-2 pi (cable
  # dress), e.g. [[-3.2, 3.2], [-3.2, 0.2], [-3.2, 3.2], [-6.28, 6.28], [-6.28, 6.28], [-3, 3]];
  # null: +-2 pi on every joint
  joint_limits: null
  min_manipulability: 0.002       # Yoshikawa's sqrt(det(J J^T)), m^3: under it is a singularity

# The press, as the authors did it: servoL one step per control period (speed x period, i.e.
# 0.1 mm every 10 ms at 1 cm/s) until the mean of the last force_window force magnitudes
# reaches the threshold.
press:
  control_period_s: 0.01          # also the backend's control step for every motion
  force_window: 4
  timeout_s: 10.0
  servo_lookahead_s: 0.1          # servoL lookahead, 0.03..0.2
  servo_gain: 300                 # servoL gain, 100..2000

# The slide: URScript force mode, compliant in base z at the slide's down force, while moveL
# follows the path; force mode first lowers the tool onto the surface.
slide:
  damping: 0.5                    # forceModeSetDamping, 0..1 (the authors' 0.5)
  gain_scaling: null              # forceModeSetGainScaling 0..1, e-Series only; null: unchanged
  z_speed_limit: 0.03             # m/s, the compliant axis's speed limit (keep it low)
  deviation_limit: 0.05           # m or rad, the other axes' allowed deviation
  blend: 0.003                    # m, blend radius between path points
  settle_s: 0.05                  # s of stillness before entering force mode

gripper:
  kind: robotiq                   # robotiq (URCap socket) | tool_output | none
  host: null                      # robotiq: defaults to robot_ip
  port: 63352                     # robotiq: the URCap's socket
  timeout_s: 2.0                  # robotiq: a reply slower than this is an error
  speed: 255                      # robotiq: 0..255
  stroke_m: 0.085                 # jaw gap at position 0 (2F-85: 85 mm)
  open_width_m: 0.048             # Release() without a width opens to this
  require_object: true            # robotiq: a Grasp that closes on nothing fails
  output_pin: 0                   # tool_output: tool digital output 0 or 1
  close_level: true               # tool_output: the level that closes the jaws
  actuation_time_s: 0.5           # tool_output: how long opening or closing takes

camera:
  source: 0                       # cv2.VideoCapture device index, or a URL / pipeline string
  images: null                    # a folder of images instead (name order; last repeats)
  calibration: camera.yaml        # from `bt-gasket calibrate`; relative to this file
  warmup_frames: 5                # frames dropped before each capture (stale buffers)

connection:
  frequency: -1.0                 # RTDE Hz; -1: 500 on e-Series, 125 on CB3
  retries: 3                      # reconnects after a lost connection, then the run fails
  retry_delay_s: 1.0
  watchdog_hz: 0.0                # >0: setWatchdog; the controller stops the script if the
                                  # backend goes quiet for longer than 1/watchdog_hz s
  upper_range_registers: false    # true when a fieldbus (EtherNet/IP, PROFINET) holds the
                                  # lower RTDE input registers

# What --dry-run pretends (nothing here touches a real robot).
dry_run:
  home_pose: null                 # world x, y, z, yaw of the TCP at home; null: from home_joints
  surface_z: 0.021                # m: pretend contact begins here (above the channels' rims)
  stiffness: 20000.0              # N/m: the pretend surface's spring
  grasp_width_m: 0.0127           # jaw gap reported after a pretend grasp (0.5 in rope)

# The cell's fixed bodies, boxes in the world frame (center and full size in m, yaw in rad):
# every target's joints are checked so that no arm link (capsules from the DH model) and not
# the gripper's body comes within `clearance` of them. null leaves a body out.
cell:
  table:          {center: [0.0, -0.075, -0.02], size: [1.2, 1.05, 0.04], yaw: 0.0}
  base_mount:     {center: [0.0, -0.42, 0.009], size: [0.2, 0.2, 0.018], yaw: 0.0}
  channel:        {center: [0.0, 0.0, 0.0071], size: [0.673, 0.068, 0.0142], yaw: 0.0}
  camera_mount:   {center: [0.0, 0.0, 0.99], size: [0.18, 0.05, 0.04], yaw: 0.0}
  obstacles: []                   # more boxes: poles, fixtures, walls
  clearance: 0.005                # m
  finger_length: 0.05             # m of jaws below the gripper body (they touch the rope)
