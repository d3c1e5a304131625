"""What a run leaves: log schema, metrics, figures, block diagrams, profiles."""
