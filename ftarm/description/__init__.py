"""Robot descriptions read safely: URDF, xacro (with a restricted evaluator) and MJCF files, their
meshes and SRDFs."""
