"""The primitive cache: what a primitive is, the memo, its store, fills and their cost."""
