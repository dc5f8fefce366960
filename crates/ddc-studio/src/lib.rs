//! The synthetic capture studio (ground truth for evaluation only).
