pub mod fake_stick;
pub mod reliability;
