# Unitree G1, 29 DoF, from example-robot-data (URDF). MuJoCo gets a free joint on the
# pelvis, a torque motor per joint (ctrlrange = URDF effort limit) and a box sole per
# foot; the URDF collision meshes do not collide.
# The URDF marks the sole with four 5 mm spheres 3 cm below the ankle-roll frame;
# the box and the corners are taken from them.
name: g1
source:
  kind: example_robot_data
  urdf: g1_description/urdf/g1_29dof_rev_1_0.urdf
  root_body: pelvis
contacts:
  - name: left_foot
    frame: left_ankle_roll_link
    offset: [0.035, 0.0, -0.035]               # [m], sole centre
    corners: &sole                             # [m], in the contact frame
      - [0.085, 0.03, 0.0]
      - [0.085, -0.03, 0.0]
      - [-0.085, -0.025, 0.0]
      - [-0.085, 0.025, 0.0]
    collision_boxes: &box
      - {half_size: [0.085, 0.03, 0.005], pos: [0.035, 0.0, -0.03]}
  - name: right_foot
    frame: right_ankle_roll_link
    offset: [0.035, 0.0, -0.035]
    corners: *sole
    collision_boxes: *box
# torque_limits: not given -> the URDF effort limits
joint_gains:
  kp:                       # [N m/rad]
    "*": 40.0
    "*_hip_*": 100.0
    "*_knee_joint": 150.0
    "*_ankle_*": 40.0
    "waist_*": 200.0
  kd:                       # [N m s/rad]
    "*": 1.0
    "*_hip_*": 2.0
    "*_knee_joint": 4.0
    "*_ankle_*": 2.0
    "waist_*": 5.0
nominal_posture:            # [rad], knees bent, soles flat
  "*_hip_pitch_joint": -0.2
  "*_knee_joint": 0.4
  "*_ankle_pitch_joint": -0.2
  left_shoulder_roll_joint: 0.2
  right_shoulder_roll_joint: -0.2
  "*_elbow_joint": 0.6
base_height: 0.7792         # [m], soles on the floor
friction: 0.7
