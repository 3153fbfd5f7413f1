//! HSMC-ESO with the ECBF-QP safety filter, LQG yaw, PD-ESO and LQR-3D.
