"""Perception: the robot's memory grid and moving-obstacle tracks, behind one interface (perception.base).

numpy only; perception imports the neutral types (rna_bullet.types), never planning or sim.
"""
