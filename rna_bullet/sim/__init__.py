"""The PyBullet side: the physics world, the robot and its lidar."""
