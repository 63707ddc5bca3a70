"""The controls of a tab: each panel shows state and reports edits through the callbacks it is given."""
