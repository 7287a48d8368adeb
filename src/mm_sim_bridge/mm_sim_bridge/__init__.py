"""PyBullet mobile-manipulator simulator node closing the loop over DDS, plus MCAP recording,
replay, reporting and the demo.
"""
