"""Control: PID + pure pursuit (seed 000 Eq 16-17) and the safety governor."""
