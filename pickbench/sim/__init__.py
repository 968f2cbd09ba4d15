"""pybullet worlds: the physics, the robots, the cameras, the objects and the scripted experts."""
