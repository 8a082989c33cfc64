"""Classic odour-search controllers, the Fuzzy Levy Taxis teacher among them (issue 4)."""
