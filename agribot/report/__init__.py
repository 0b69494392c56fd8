"""Run records: events, metrics, expectations and the report figure."""
