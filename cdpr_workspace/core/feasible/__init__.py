"""The wrench-feasible workspace (WFW): cable force limits, the platform's weight, a required wrench set.

Plugs in where it differs from wrench closure -- membership (`margin`: capacity margin by
hyperplane shifting) and the first crossing along a ray (`rays`), each with a certificate --
and shares the hull measures of `core.hull`.
"""
