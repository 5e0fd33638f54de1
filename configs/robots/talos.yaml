# PAL Talos (reduced model: legs, torso, arms, grippers, head) from example-robot-data.
# The sole frames (left_sole_link, right_sole_link) are fixed-joint links; MuJoCo keeps
# them as bodies because the loader disables body fusion.
# The corners bound the foot collision mesh (x from -11.6 to +10.4 cm, y +-6.7 cm).
name: talos
source:
  kind: example_robot_data
  urdf: talos_data/robots/talos_reduced.urdf
  root_body: base_link
contacts:
  - name: left_foot
    frame: left_sole_link
    corners: &sole
      - [0.104, 0.067, 0.0]
      - [0.104, -0.067, 0.0]
      - [-0.116, -0.067, 0.0]
      - [-0.116, 0.067, 0.0]
    collision_boxes: &box
      - {half_size: [0.110, 0.067, 0.0025], pos: [-0.006, 0.0, 0.0025]}
  - name: right_foot
    frame: right_sole_link
    corners: *sole
    collision_boxes: *box
# torque_limits: not given -> the URDF effort limits
joint_gains:
  kp: 300.0                 # [N m/rad]
  kd: 10.0                  # [N m s/rad]
nominal_posture:            # [rad], 'half_sitting' of example-robot-data's talos.srdf
  arm_left_1_joint: 0.25847
  arm_left_2_joint: 0.173046
  arm_left_3_joint: -0.0002
  arm_left_4_joint: -0.525366
  arm_left_7_joint: 0.1
  arm_right_1_joint: -0.25847
  arm_right_2_joint: -0.173046
  arm_right_3_joint: 0.0002
  arm_right_4_joint: -0.525366
  arm_right_7_joint: 0.1
  "leg_*_3_joint": -0.411354
  "leg_*_4_joint": 0.859395
  "leg_*_5_joint": -0.448041
  "leg_*_6_joint": -0.001708
  torso_2_joint: 0.006761
base_height: 1.01927        # [m], soles on the floor
friction: 0.7
