"""A test double of Kinova's `kortex_api` (2.6): the modules, classes, methods and message
fields `assemblyrl.backends.kortex` uses, by Kinova's names, driving an arm of the test's
choosing (`_device`) and able to abort, hang, drop the link or refuse a login on request."""
