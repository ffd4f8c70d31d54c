# sensors=realistic: a Sensors block (falldet/sim/blocks/sensors.py) between the plant and the logger; the samples
# table gains the meas_* columns and the experiments compute features from them only
# (falldet/learn/estimation.py: estimated contact mode, leg odometry). Standard deviations of one sample, SI units.
kind: realistic
# 33 Hz, at the logger's 0.03 s instants. Real robots sample at ~1 kHz, but every sensor sample costs one
# evaluation of the plant on the step interpolant: 33 Hz costs ~15-20 % more simulation time than ideal,
# 66.7 Hz ~38 %, 100 Hz ~59 % (docs/ARCHITECTURE.md, "Realistic sensing").
period: 0.03
# One sample (30 ms at this rate) between measurement and publication.
delay: 1
# Overridden per trajectory by the data set: [dataset.seed, trajectory_id, 2].
seed: [0, 0, 2]
# Joint encoders: a 17-bit single-turn absolute encoder (the class of RLS AksIM-2 / Renishaw RESOLUTE,
# 2 pi / 2^17 = 4.8e-5 rad per count), noise about one count RMS.
encoder_bits: 17
encoder_noise: 4.8e-5
# Joint rates: finite differences of the encoder readings, first-order low-pass at 10 Hz (a servo drive's
# velocity filter, scaled to stay below the 16.7 Hz Nyquist limit of the 33 Hz sampling).
velocity_cutoff: 10.0
# Torso IMU: a MEMS industrial IMU / AHRS of the class of the Microstrain 3DM-GX5-25 or a Bosch BMI088 with a
# fusion filter. Pitch: attitude noise ~0.06 deg RMS, alignment bias ~0.1 deg, bias wander 2e-4 rad/sqrt(s).
imu_pitch_noise: 1.0e-3
imu_pitch_bias: 2.0e-3
imu_pitch_bias_walk: 2.0e-4
# Pitch rate (gyro): noise density ~0.005 deg/s/sqrt(Hz) (8.7e-5 rad/s/sqrt(Hz)) over a ~30 Hz bandwidth -> 5e-4 rad/s;
# turn-on bias ~0.06 deg/s (1e-3 rad/s); bias random walk 1e-4 rad/s/sqrt(s) (bias instability ~8 deg/h class).
imu_rate_noise: 5.0e-4
imu_rate_bias: 1.0e-3
imu_rate_bias_walk: 1.0e-4
# Heel and toe force sensors: a 6-axis strain-gauge load cell (the class of ATI Mini85 / Delta, 1-2 kN range,
# resolution ~0.25-0.5 N): noise 1 N per axis, zero offset after taring ~0.1 % of full scale (2 N) per trajectory.
force_noise: 1.0
force_offset: 2.0
# A whole 3D robot's further channels (robot=g1_3d, robot=talos_3d): the IMU's accelerometer, ~0.01 m/s^2 RMS over
# ~30 Hz (a BMI088-class noise density, ~175 ug/sqrt(Hz)), and the 6-axis foot sensors' moments (the load cell's
# 1 N over a ~5 cm arm: 0.05 N m; zero offset 0.1 N m after taring).
imu_accel_noise: 0.01
torque_noise: 0.05
torque_offset: 0.1
