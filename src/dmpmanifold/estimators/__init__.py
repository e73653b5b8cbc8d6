"""estimators stage of dmpmanifold."""
