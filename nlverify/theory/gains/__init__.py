"""Gain conditions of the article's robot controllers (Props. 4-8, computed torque, Tomei's adaptive PD) and their explicit thresholds."""
