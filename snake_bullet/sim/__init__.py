"""Physics: the physics config, friction laws, joint trajectory and the engines."""
