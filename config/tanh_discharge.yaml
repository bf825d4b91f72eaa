# Flow-dependent discharge coefficients C_d = C_d,max tanh(2 lambda / lambda_crit)
# instead of the default constant C_d = C_d,max; see docs/model.md#discharge.
/**:
  ros__parameters:
    discharge_law: tanh
