# Acoustic model (sitl/acoustics): emission surrogate, bands, atmosphere, ground grid.
# SI units; levels in dB (sound power re 1 pW, pressure re 20 uPa). Loaded by
# sitl.acoustics.config.load_config(); these values are also the code's defaults.

emission:
  # directivity (mic mean spectra kriged across angle + rpm residual; best on held-out flight
  # windows, `sitl acoustics train`) | dnn (paper's network, 5-13-40-63) | poly (Wunderli-style)
  model: directivity
  weights: null           # .npz file; null = the shipped sitl/acoustics/data/m300_<model>.npz
  # Rotor-speed similarity (emission.py): sound power ~ rpm^(K/10), frequencies ~ rpm.
  # K = 50: trailing-edge broadband noise scales with tip speed^5. The M300 data spans
  # only 1 % of mean rpm and cannot fix K.
  rpm_exponent: 50.0
  tones: true             # BPF harmonics below 306 Hz from thrust and torque (Gutin + thickness)
  # One blade of the paper's rotor (tmotor28 shape at D = 0.6 m): sum over the 8 BEMT
  # annuli of 0.685 * c * t * dr with t/c = 0.12 (NACA 4412 / GOE sections), in m^3.
  blade_volume_m3: 4.75e-5
  effective_radius_frac: 0.8   # Gutin's equivalent source radius, fraction of the tip radius

bands: third_octave       # third_octave (IEC 61260, 40 Hz - 12.5 kHz) | measured (63 x 1/12 octave)

atmosphere:               # ISO 9613-1 absorption, sound speed and density
  temperature_C: 15.0
  humidity_pct: 60.0
  pressure_kPa: 101.325

grid:                     # ground receivers (paper: Propagation Model, appendix table)
  spacing_m: 1.0
  radius_m: 14.0          # radius culling around the vehicle's ground point
  n: null                 # cells per side; null = cover the ground track plus the radius
  height_m: 0.0           # receiver height above ground (paper: 0)

frame_dt_s: 0.1           # acoustic frame for maps, LAmax and max(SWL): independent of the sim step

noise_cost:
  p: 12                   # exponent of the paper's ||s||_p^p + max(s)

receivers:                # receiver noise objectives (sitl.acoustics.receivers; `sitl simulate --json`)
  lamax_limit_dBA: 65.0   # exposed_area_m2: ground area whose LAFmax (F, 125 ms) exceeds this
  exclude_radius_m: 20.0  # leave out receivers this close (horizontally) to take-off and landing
  loudness: true          # ISO 532-1 Zwicker N5 and DIN 45692 sharpness at the most exposed receiver
  field_type: free        # free | diffuse (ISO 532-1)

keep_series: false        # keep the per-frame receiver levels (sparse) in the result (costs a log each)
