# ergoCub (IIT) MJCF, kept outside the repository (BSD-3-Clause, see its LICENSE).
# Each foot (body *_ankle_2) collides through two 11.7 x 10 cm boxes (front and rear)
# whose bottom faces form one 23.6 x 10 cm sole, 7.02 cm below the ankle-roll frame.
# The contact frame is at the sole centre; the corners are the sole's.
name: ergocub
source:
  kind: mjcf
  path: ../shared/robots/ergocub/ergocub.xml   # relative to the working directory
contacts:
  - name: left_foot
    frame: l_ankle_2
    offset: [0.075625, 0.0, -0.0702]           # [m]
    corners: &sole
      - [0.118125, 0.05, 0.0]
      - [0.118125, -0.05, 0.0]
      - [-0.118125, -0.05, 0.0]
      - [-0.118125, 0.05, 0.0]
  - name: right_foot
    frame: r_ankle_2
    offset: [0.075625, 0.0, -0.0702]
    corners: *sole
# torque_limits: not given -> the MJCF actuators' ctrlrange (150 N m)
joint_gains:
  kp: 100.0                 # [N m/rad]
  kd: 5.0                   # [N m s/rad]
nominal_posture:            # [rad], knees bent, soles flat
  "*_hip_pitch": 0.3
  "*_knee": -0.6
  "*_ankle_pitch": -0.3
  "*_shoulder_roll": 0.3
  "*_elbow": 0.5
base_height: 0.7473         # [m], soles on the floor
friction: 0.7
