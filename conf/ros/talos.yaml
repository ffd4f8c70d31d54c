# PAL Robotics' Talos (example-robot-data talos_full_v2.urdf) read as the reduced planar robot=talos (docs/robots.md)
# through the whole robot's kinematics (docs/logs.md "Whole robots"): the map names topics and URDF frames only.
# Each planar joint is the reduction's (the mean of the two legs' pitch joints from their half_sitting angles), the
# planar torso angle the pelvis's pitch, brought from the IMU's link through torso_1_joint and torso_2_joint at
# their measured angles (so the torso joints stay out of the foot angle), and heel and toe forces from the ankle
# sensors by their frames. PAL's drivers stamp each reading when it was taken.
name: talos
robot: talos
model: planar
whole: talos
stamps: acquisition
time_origin: first
joint_states: /joint_states
# A driver's velocities are not the filtered 33 Hz encoder differences a sensors=realistic model learnt from:
# leave them out, and detect filters the rates from the held encoders as falldet's sensors do
velocities: false
imu:
  topic: /base_imu
  link: imu_link  # on torso_2_link
feet:
  kind: frames
  # the ankle force/torque sensors; each reading the floor's wrench on the foot in its frame, about its origin
  wrenches:
    - {topic: /left_ankle_ft, frame: leg_left_6_link}
    - {topic: /right_ankle_ft, frame: leg_right_6_link}
