"""Classical USM controllers usable as policies (thesis chapter 3). Built on ``usm_gym``."""
