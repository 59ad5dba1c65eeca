//! A physics plant of Pepper behind the hw-interface traits: rigid bodies with real wheel contacts, pushes, slopes, sensor defects.
