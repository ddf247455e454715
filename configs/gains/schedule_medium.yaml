# Table 2, Case A: the soft landing of the paper's Figures 5-8.
# Table 2 prints b_f in "Nm"; the unit is N s/m (docs/model.md §10).
m_fx_kg: 10.0
m_fy_kg: 10.0
b_fx_nspm: 1000.0
b_fy_nspm: 1000.0
k_fx_npm: 8.0
k_fy_npm: 8.0
