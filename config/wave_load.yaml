# Parameters of wave_load_node (SI units), at their defaults. cylinder_hydro/parameters.py
# is the reference (`wave_load_node --help` lists it with the ranges); a test holds this
# file to it.
wave_load_node:
  ros__parameters:
    radius: 1.0                   # m
    draft: 1.0                    # m, below 2 radius
    density: 1025.0               # kg/m^3
    gravity: 9.81                 # m/s^2
    length: 1.0                   # m; published forces are per metre times this
    time_step: 0.05               # s, time between elevation samples = one or more BEM steps
    min_steps_per_period: 40.0    # BEM steps per tuning period at least (sub-steps per sample)
    wave_frequency: 0.0           # rad/s, encounter; 0 = identify from the stream
    body: fixed                   # fixed | free (free: sway and heave on motion/pose, motion/twist)
    frame_id: base_link
    drift_window: 60.0            # s
    record_path: ''               # empty: no recording; *.mcap file or bag directory
    current_resolution: 0.01      # m/s; models for multiples of it; WARN beyond it
    current_time_constant: 2.0    # s, low-pass of the measured current; 0 = unfiltered
    current_hysteresis: 0.75      # x current_resolution the filtered current moves to retarget
    fs_condition: second-order    # nk | linear | second-order
    identification_window: 20.0   # s
    identification_interval: 1.0  # s between refits of the regular-wave identification
    max_components: 1             # 1: regular wave; more: tones of an irregular sea
    damping_zone: 2.5             # wavelengths of the wave at 0.6 of the tuning frequency at each end; 0 = none
    frequency_tolerance: 0.05     # relative change of the peak frequency that retunes
    max_current_jump: 0.5         # m/s; a larger change is taken once it lasts 1 s
    latency: 0.0                  # s the outputs lag the stream (estimate for an earlier sample); 0 = forecast
    build_delay: 1.0              # s of samples a new model is built in the background
