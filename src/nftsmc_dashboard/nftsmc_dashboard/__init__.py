"""A web dashboard of the live loop: live plots of the loop topics and a control for every
parameter of controller, observer and plant (docs/dashboard.md)."""
