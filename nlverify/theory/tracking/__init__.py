"""Tracking a reference q_d(t): the error dynamics of computed torque and their decay rate."""
