# PAL Robotics' Talos read as the reduced planar robot=talos by a map of axes and offsets written by hand, as a robot
# falldet has no whole model of is mapped (docs/logs.md "The topic map"). ros=talos reads the same topics through
# the whole URDF instead: this map's constant IMU offset credits the motion of torso_2_joint, which the IMU rides
# above, to the foot (docs/logs.md "Whole robots" measures the difference). Wall-clock header stamps (t = 0 at the
# bag's first mapped message), taken as publication times.
name: talos_axes
robot: talos
time_origin: first
joint_states: /joint_states
# A driver's velocities are not the filtered 33 Hz encoder differences a sensors=realistic model learnt from:
# leave them out, and detect computes the rates from the held encoders as falldet's Sensors block does
velocities: false
# Planar joint = sign * (mean of the left and right pitch joints - their half_sitting angle): the reduction puts
# the planar joint at the mean of the two legs' pitch joints, q = 0 at the SRDF's half_sitting, and the 3D chain
# runs pelvis -> foot while the planar one runs foot -> torso, so q_planar = -(q_3d - q_standing) (each joint's
# axis is +y with the robot facing +x: falldet/robots/reduce/humanoids.py signs (1, 1, 1)).
ankle: {names: [leg_left_5_joint, leg_right_5_joint], sign: -1, offset: -0.448041}
knee: {names: [leg_left_4_joint, leg_right_4_joint], sign: -1, offset: 0.859395}
hip: {names: [leg_left_3_joint, leg_right_3_joint], sign: -1, offset: -0.411354}
imu:
  # sensor_msgs/Imu of imu_link (on torso_2_link, rpy = (pi, 0, pi/2)): x left, y forward, z down. The topic names
  # here are PAL's; change them to your driver's
  topic: /base_imu
  axis: x  # the robot's left
  up: -z   # z points down
  # half_sitting has torso_2_joint at 0.006761 rad (leaning forward), so the IMU reads that pitch when the planar
  # torso angle is 0 (tests/logs/test_ros.py checks it with Pinocchio on the 3D model)
  offset: 0.006761
feet:
  kind: wrench
  # The ankle force/torque sensors, frame leg_{left,right}_6_link: axes as the sole's (x forward, z up), origin
  # above the sole's centre at the ankle axis, 0.107398 m above the lowest point of the feet (the planar sole);
  # the reading taken as the ground's wrench on the foot (the 1.6 kg of leg_6_link below the sensor neglected)
  wrenches:
    - {topic: /left_ankle_ft, forward: x, up: z, sign: 1, position: [0.0, 0.107398]}
    - {topic: /right_ankle_ft, forward: x, up: z, sign: 1, position: [0.0, 0.107398]}
