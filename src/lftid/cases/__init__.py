"""Built-in cases: models and data sets to learn on and to test against.

* :mod:`~lftid.cases.cubic_damper`: a forced oscillator with a cubic damper
  (an LFT), simulated data;
* :mod:`~lftid.cases.hfb320`: the HFB-320 longitudinal flight-test case
  (a state-space model) and its real data;
* :mod:`~lftid.cases.generic_uav`: our documented stand-in for the paper's
  38-state aeroservoelastic UAV.
"""
