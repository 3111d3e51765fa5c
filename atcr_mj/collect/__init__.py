"""The collection cycle of an ATCR: approach a parked trolley, dock with a mink-driven hitch
arm, latch, tow it to a drop-off pose, release it and drive away (issue 14)."""
