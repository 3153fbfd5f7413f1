"""Test controller: 3 N m of tilt torque about x, every step, whatever the state (a law that
would tip the robot over; the run's `[safety] filter` must keep it inside the tilt bound)."""

import ballbot

if __name__ == "__main__":
    ballbot.run(lambda inp: [3.0, 0.0, 0.0])
