"""Shipped assets of ``atcr_mj`` (installed as the package ``atcr_mj.models``): the MJCF
files and the chi(mu) calibration. Read them through ``atcr_mj.world.assets``."""
