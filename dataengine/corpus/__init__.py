"""A whole corpus: its spec (many profiles, one file), the build that converts, validates, mixes and reports
each profile (build, inputs), the CapNorm mixture and the HTML report."""
