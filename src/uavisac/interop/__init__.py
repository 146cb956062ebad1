"""Bridges from uavisac to other tracking libraries (optional extras).

- :mod:`uavisac.interop.stonesoup`: uavisac's radar, UAV platform, (P1) reward and design as
  Stone Soup components (``pip install uavisac[stonesoup]``).
"""
