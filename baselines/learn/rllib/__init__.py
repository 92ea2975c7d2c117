"""Ray RLlib: `training` (the env for RLlib, the hunt metrics, PPO's config, the export; needs Ray) and
`policy` (the exported format and `RLlibPolicy`, torch only, no Ray)."""
