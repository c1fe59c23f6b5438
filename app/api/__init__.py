"""HTTP layer: thin routers over the pure core (app.model, app.symbolic, app.numeric)."""
