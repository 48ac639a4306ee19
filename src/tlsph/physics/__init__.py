"""The material physics, independent of any discretisation: elastic constants and wave speeds, damage laws,
nonlocal weights and the material update of a point. Units: mm, tonne, s, N, MPa, mJ."""
