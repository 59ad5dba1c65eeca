//! C ABI over the controller for a robot firmware image.
