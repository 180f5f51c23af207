"""MuJoCo's side of hdplan: scenes, their collision checks and certificates.

Importing this package does not import ``mujoco``; its modules do.
"""
