//! Certified time-optimal flat trajectories, obstacles, RRT* and Algorithm 2.
