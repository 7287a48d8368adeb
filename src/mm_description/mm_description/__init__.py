"""The robots as data: the paper's mobile manipulator as an installed URDF, generated from the
controllers' single definitions (Table 1 arm, platform geometry).
"""
