"""The planners: RNA (paper Sections 3-4) and the D* Lite and A* baselines, behind one interface."""
