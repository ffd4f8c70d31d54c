# Unitree's whole G1 (robot=g1_3d, g1_29dof_rev_1_0.urdf) through its own kinematics (docs/logs.md "Whole robots"),
# as a ROS 2 bridge of its low-level state would publish it: the legs, the waist and the arms on JointState topics
# of their own, the pelvis IMU by its link, a 6-axis sensor under each foot by its frame (the G1 ships without foot
# force sensors; these are the simulation's, on the ankle roll links). Stamped when each reading was taken.
name: g1_3d
robot: g1
model: whole
whole: g1
stamps: acquisition
time_origin: first
joint_topics:
  - {topic: /g1/legs/joint_states, joints: ["*_hip_*", "*_knee_*", "*_ankle_*"]}
  - {topic: /g1/waist/joint_states, joints: ["waist_*"]}
  - {topic: /g1/arms/joint_states, joints: ["*_shoulder_*", "*_elbow_*", "*_wrist_*"]}
velocities: false
imu:
  topic: /g1/imu/pelvis
  link: imu_in_pelvis
feet:
  kind: frames
  wrenches:
    - {topic: /g1/left_foot/wrench, frame: left_ankle_roll_link}
    - {topic: /g1/right_foot/wrench, frame: right_ankle_roll_link}
