description: >-
  Table 2 Case B, the paper's bounce and escape (Figure 4): released at 10.85 m with
  -0.4 m/s under 1 mm/s^2, touching down at 24.29 s (docs/model.md §8).
lander: ../lander.yaml
gains: ../gains/case_b.yaml
ground: ../ground.yaml
gravity_mps2: 0.001
initial:
  body_height_m: 10.85
  descent_velocity_mps: -0.4
  hip_rad: 0.7068583470577035
  knee_rad: 0.7068583470577035
duration_s: 90.0
# The paper's Figures 5-6 need Eq. (7) as written (docs/model.md §7).
contact_law: kelvin_voigt
