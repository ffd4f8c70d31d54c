# falldet's own bags (+experiment=export writes them; docs/logs.md "ROS 2 bags"): the measured signals of
# sensors=realistic, one topic per sensor, stamped on the simulation clock (t = 0 at the start of the simulation).
name: falldet
robot: ""  # any planar robot: the bags do not say which (detect.robot=NAME checks it)
time_origin: zero
joint_states: /joint_states  # sensor_msgs/JointState: names ankle, knee, hip; velocity the measured rates
velocities: true  # the rates the Sensors block measured (filtered encoder differences), as the model learnt them
ankle: {names: [ankle], sign: 1, offset: 0.0}
knee: {names: [knee], sign: 1, offset: 0.0}
hip: {names: [hip], sign: 1, offset: 0.0}
imu:
  topic: /imu/torso  # sensor_msgs/Imu on the torso; frame x forward, y left, z up (REP 103)
  axis: y
  up: z
  offset: 0.0
feet:
  kind: points
  # geometry_msgs/WrenchStamped, force in the foot frame (x along the sole to the toe, z normal), the ground's
  # force on the foot; torque 0
  heel: [{topic: /foot/heel/force, forward: x, up: z, sign: 1}]
  toe: [{topic: /foot/toe/force, forward: x, up: z, sign: 1}]
