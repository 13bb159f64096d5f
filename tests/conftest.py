"""Shared test setup: nothing; MUJOCO_GL is chosen by ``wheelchair_twin.twin`` itself."""
