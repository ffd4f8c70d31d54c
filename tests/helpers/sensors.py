"""Sensor settings shared by the sensor and estimation tests."""

from __future__ import annotations

#: Every noise, bias, offset and quantisation of ``SensorsConfig(kind="realistic")`` off: measured = true (delayed).
QUIET: dict[str, float | int] = {
    "encoder_noise": 0.0, "encoder_bits": 0, "imu_pitch_noise": 0.0, "imu_pitch_bias": 0.0,
    "imu_pitch_bias_walk": 0.0, "imu_rate_noise": 0.0, "imu_rate_bias": 0.0, "imu_rate_bias_walk": 0.0,
    "force_noise": 0.0, "force_offset": 0.0,
}
