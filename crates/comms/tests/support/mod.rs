pub mod fake_stick;
