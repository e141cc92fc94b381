//! Vehicle-bridge interaction simulator.
