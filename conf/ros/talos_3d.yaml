# PAL Robotics' whole Talos (robot=talos_3d, talos_full_v2.urdf) through its own kinematics (docs/logs.md "Whole
# robots"): every joint by its URDF name from the JointState topics, the IMU by its link, the ankle sensors by their
# frames. No signs or offsets: the URDF says how the sensors sit. The topics are PAL's; the joints come on one
# topic, as PAL's driver publishes them, and each reading is stamped when it was taken.
name: talos_3d
robot: talos
model: whole
whole: talos
stamps: acquisition
time_origin: first
joint_states: /joint_states
velocities: false  # a driver's velocities are not the rates the model learnt: filtered from the encoders instead
imu:
  topic: /base_imu
  link: imu_link  # on torso_2_link: the base's orientation comes through torso_1_joint and torso_2_joint
feet:
  kind: frames
  wrenches:
    - {topic: /left_ankle_ft, frame: leg_left_6_link}
    - {topic: /right_ankle_ft, frame: leg_right_6_link}
