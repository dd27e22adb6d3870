//! Element loops into a fixed sparse pattern (issue: energies and assembly).
