"""adaptation stage of dmpmanifold."""
