"""Plant model of a two-finger gripper holding an object (translational and rotational Coulomb slip, contact stiffness, lift), object catalog, simulator node and gripper driver node."""
