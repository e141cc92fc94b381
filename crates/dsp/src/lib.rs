//! Signal chain.
