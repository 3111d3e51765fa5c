"""Pure-numpy control library: plant model, references, disturbances, funnel, observers,
controllers and the wheel mapper.

Every array is batched over a leading axis ``N`` (one row per simulation), so the same code
serves a single run (``N = 1``) and a sweep (``N = 1000``). Nothing here imports MuJoCo.
"""
