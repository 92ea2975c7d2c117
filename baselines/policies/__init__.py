"""Team policies: the protocol every team policy follows (`protocol`), the lazy registry behind
`baselines.make` (`registry`), the one episode loop (`rollout`) and the scripted controllers (`scripted`)."""
