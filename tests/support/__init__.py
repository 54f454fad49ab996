"""Support code of the tests (and of the benches that compare against it): independent reference paths."""
