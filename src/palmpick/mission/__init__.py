"""The synthetic harvesting mission: the scene, the operator, and the session they run in (palmpick.session)."""
