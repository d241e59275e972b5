"""Emergencies: falls and calls for help reported, the robot sent to the person, the dialogue, staff called."""
