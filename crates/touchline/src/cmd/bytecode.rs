//! `touchline bytecode`: assemble and disassemble high-level programs.

use std::process::ExitCode;

use anyhow::{Context, bail};
use clap::Subcommand;
use protocol::{Instruction, MAX_PROGRAM_LEN, Program};

use super::packet::{parse_hex, to_hex};

#[derive(Subcommand)]
pub enum BytecodeCmd {
    /// Assemble "spin 900; move 300; kick 200; open; close; speed 200; wait 100; brake 50; seq 7" to hex.
    Asm { text: String },
    /// Disassemble hex back to the text form.
    Disasm { hex: String },
}

pub fn run(cmd: BytecodeCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        BytecodeCmd::Asm { text } => {
            let program = assemble(&text)?;
            let mut out = [0u8; MAX_PROGRAM_LEN];
            let n = program.encode(&mut out)?;
            println!("{}", to_hex(&out[..n]));
        }
        BytecodeCmd::Disasm { hex } => {
            let bytes = parse_hex(&hex)?;
            let program = Program::decode(&bytes).context("cannot disassemble")?;
            println!("{}", disassemble(&program));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The text form: instructions separated by `; `.
pub fn disassemble(program: &Program) -> String {
    program
        .instructions()
        .iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join("; ")
}

/// Parse the text form; statements are separated by `;` or newlines.
pub fn assemble(text: &str) -> anyhow::Result<Program> {
    let mut items = Vec::new();
    for stmt in text.split([';', '\n']) {
        let mut words = stmt.split_whitespace();
        let Some(mnemonic) = words.next() else {
            continue;
        };
        let args: Vec<&str> = words.collect();
        items.push(parse_statement(mnemonic, &args, stmt.trim())?);
    }
    Ok(Program::from_instructions(&items)?)
}

fn parse_statement(mnemonic: &str, args: &[&str], stmt: &str) -> anyhow::Result<Instruction> {
    let want = |n: usize| -> anyhow::Result<()> {
        if args.len() != n {
            bail!(
                "{mnemonic:?} takes {n} argument{} but got {} in {stmt:?}",
                if n == 1 { "" } else { "s" },
                args.len()
            );
        }
        Ok(())
    };
    let num = |lo: i64, hi: i64| -> anyhow::Result<i64> {
        want(1)?;
        let tok = args[0];
        let v = parse_int(tok).with_context(|| format!("bad number {tok:?} in {stmt:?}"))?;
        if !(lo..=hi).contains(&v) {
            bail!("{tok:?} out of range {lo}..={hi} for {mnemonic:?} in {stmt:?}");
        }
        Ok(v)
    };
    let u16_arg = || num(0, u16::MAX.into()).map(|v| v as u16);
    let i16_arg = || num(i16::MIN.into(), i16::MAX.into()).map(|v| v as i16);
    Ok(match mnemonic.to_ascii_lowercase().as_str() {
        "wait" => Instruction::Wait(u16_arg()?),
        "brake" => Instruction::Brake(u16_arg()?),
        "move" => Instruction::Move(i16_arg()?),
        "spin" => Instruction::Spin(i16_arg()?),
        "kick" => Instruction::Kick(u16_arg()?),
        "speed" => Instruction::Speed(num(0, 255)? as u8),
        "seq" => Instruction::Seq(u16_arg()?),
        "open" => {
            want(0)?;
            Instruction::OpenGrabbers
        }
        "close" => {
            want(0)?;
            Instruction::CloseGrabbers
        }
        _ => bail!(
            "unknown instruction {mnemonic:?} (expected wait, brake, move, spin, kick, open, close, speed, seq)"
        ),
    })
}

fn parse_int(tok: &str) -> anyhow::Result<i64> {
    let (neg, body) = match tok.strip_prefix('-') {
        Some(b) => (true, b),
        None => (false, tok.strip_prefix('+').unwrap_or(tok)),
    };
    if !body.starts_with(|c: char| c.is_ascii_digit()) {
        bail!("not a number");
    }
    let v = match body.strip_prefix("0x").or_else(|| body.strip_prefix("0X")) {
        Some(h) => i64::from_str_radix(h, 16)?,
        None => body.parse::<i64>()?,
    };
    Ok(if neg { -v } else { v })
}
