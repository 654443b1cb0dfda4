"""The real vehicle: which devices it has (``robot.yaml``) and the loop that runs them."""
