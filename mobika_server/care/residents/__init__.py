"""Residents: who the robot cares for, where they live and how they like to be approached."""
