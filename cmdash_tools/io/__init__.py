"""One reader and one writer per format of docs/formats.md, validating at the boundary."""
