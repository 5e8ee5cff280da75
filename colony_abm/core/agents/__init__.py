"""The agents engine: every step taken by the Mesa agents' own Robot.step, in plain Python."""
