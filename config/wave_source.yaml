# Parameters of wave_source (SI units), at their defaults. cylinder_hydro/parameters.py
# is the reference (`wave_source --help` lists it with the ranges); a test holds this
# file to it.
wave_source:
  ros__parameters:
    kind: regular                 # regular | bichromatic | jonswap
    amplitude: 0.1                # m, wave 1
    frequency: 2.0                # rad/s, intrinsic, wave 1
    phase: 0.0                    # rad, wave 1
    amplitude2: 0.05              # m, bichromatic wave 2
    frequency2: 2.5               # rad/s, intrinsic, bichromatic wave 2
    phase2: 0.0                   # rad, bichromatic wave 2
    hs: 0.2                       # m, jonswap significant wave height
    tp: 3.0                       # s, jonswap peak period
    gamma: 3.3                    # jonswap peak enhancement
    n_components: 50              # jonswap components
    seed: 0                       # jonswap random phases
    rate: 20.0                    # Hz, publication rate; wave_load_node time_step = 1 / rate
    current: 0.0                  # m/s
    current_interpolation: step   # step: piecewise constant; linear: ramps between the points
    # current_schedule: [0.0, 0.0, 30.0, 0.2]   # optional: t0, U0, t1, U1, ... (s, m/s)
    # With linear, [0.0, 0.0, 20.0, 0.0, 50.0, 0.5] ramps 0 -> 0.5 m/s over 20-50 s, and a
    # time given twice is a step: [0.0, 0.2, 20.0, 0.2, 20.0, 0.4]. The elevation stays
    # phase-continuous: the waves keep their wavenumbers, the encounter frequency changes.
