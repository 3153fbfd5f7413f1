//! Extended state observers per tilt plane and the yaw Kalman filter.
