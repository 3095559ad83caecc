"""Rotation geometry on the unit-quaternion sphere S^3 and the chart cells the optimisers partition."""
