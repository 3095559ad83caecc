"""Analyses of found grasps beyond their nominal score (robustness under perturbation)."""
