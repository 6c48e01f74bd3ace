"""MuJoCo model files of usm-gym, found at run time through :mod:`importlib.resources`."""
