"""Watching a result in the browser: the local viewer and its MuJoCo Studio adapter."""
