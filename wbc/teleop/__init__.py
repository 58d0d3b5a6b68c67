"""wbc.teleop: the interactive viser viewer of the simulated mobile WAM (teleop and trial replay)."""
