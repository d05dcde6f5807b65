"""Monte-Carlo studies of deployment planners: spec, grid, executors, store, statistics."""
