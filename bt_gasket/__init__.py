"""bt-gasket: a behaviour-tree task executive for deformable gasket assembly.

The MuJoCo twin chooses its headless GL default where it is built
(bt_gasket.backends.mujoco), so importing the package changes no environment variable.
"""

__version__ = "0.1.0"
