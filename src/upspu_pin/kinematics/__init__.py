"""Closed-chain kinematics: inverse and forward position, and the Jacobians."""
