use proptest::prelude::*;
use protocol::{
    AddressFilter, DataRepr, DeviceId, Instruction, Packet, Program, Receiver, Repr, base64,
    trim_line_end,
};

fn device() -> impl Strategy<Value = DeviceId> {
    prop::sample::select(DeviceId::ALL.to_vec())
}

fn instruction() -> impl Strategy<Value = Instruction> {
    prop_oneof![
        any::<u16>().prop_map(Instruction::Wait),
        any::<u16>().prop_map(Instruction::Brake),
        any::<i16>().prop_map(Instruction::Move),
        any::<i16>().prop_map(Instruction::Spin),
        any::<u16>().prop_map(Instruction::Kick),
        Just(Instruction::OpenGrabbers),
        Just(Instruction::CloseGrabbers),
        any::<u8>().prop_map(Instruction::Speed),
        any::<u16>().prop_map(Instruction::Seq),
    ]
}

proptest! {
    #[test]
    fn base64_roundtrip(data in prop::collection::vec(any::<u8>(), 0..100)) {
        let mut enc = [0u8; 200];
        let n = base64::encode(&data, &mut enc).unwrap();
        prop_assert_eq!(n, base64::encoded_len(data.len()));
        let mut dec = [0u8; 100];
        let m = base64::decode(&enc[..n], &mut dec).unwrap();
        prop_assert_eq!(&dec[..m], &data[..]);
    }

    #[test]
    fn frame_emit_then_parse_is_identity(
        target in device(),
        source in device(),
        payload in prop::collection::vec(any::<u8>(), 0..80),
    ) {
        let repr = DataRepr { target, source, payload: &payload };
        let mut line = [0u8; 128];
        let n = repr.emit(&mut line).unwrap();
        prop_assert_eq!(&line[n - 2..n], b"\r\n");
        let p = Packet::new_checked(trim_line_end(&line[..n])).unwrap();
        let mut buf = [0u8; 80];
        prop_assert_eq!(Repr::parse(&p, &mut buf).unwrap(), Repr::Data(repr));
        // The ack echoes the checksum.
        let ack = protocol::AckRepr::for_packet(&p).unwrap();
        prop_assert_eq!(ack.target, source);
        prop_assert_eq!(ack.checksum, p.checksum());
    }

    #[test]
    fn program_encode_then_decode_is_identity(items in prop::collection::vec(instruction(), 0..30)) {
        let mut p = Program::new();
        for i in items {
            // Keep what fits, the refusal is tested separately.
            let _ = p.try_push(i);
        }
        let mut out = [0u8; 64];
        let n = p.encode(&mut out).unwrap();
        prop_assert!(n <= protocol::MAX_PROGRAM_LEN);
        prop_assert_eq!(Program::decode(&out[..n]).unwrap(), p);
    }

    #[test]
    fn program_decoder_never_panics(bytes in prop::collection::vec(any::<u8>(), 0..64)) {
        if let Ok(p) = Program::decode(&bytes) {
            let mut out = [0u8; 64];
            let n = p.encode(&mut out).unwrap();
            prop_assert_eq!(&out[..n], &bytes[..]);
        }
    }

    #[test]
    fn receiver_resyncs_after_garbage(
        garbage in prop::collection::vec(any::<u8>(), 0..300),
        payload in prop::collection::vec(any::<u8>(), 0..=40),
    ) {
        let mut rx = Receiver::<60>::new(AddressFilter::only(DeviceId::ROBOT_2));
        for &b in &garbage {
            let _ = rx.push(b);
        }
        let _ = rx.push(b'\n');
        let repr = DataRepr { target: DeviceId::ROBOT_2, source: DeviceId::COMPUTER, payload: &payload };
        let mut line = [0u8; 64];
        let n = repr.emit(&mut line).unwrap();
        let mut got = 0;
        for &b in &line[..n] {
            if let Some(Ok(p)) = rx.push(b) {
                let mut buf = [0u8; 40];
                prop_assert_eq!(p.decode_payload(&mut buf).unwrap(), &payload[..]);
                got += 1;
            }
        }
        prop_assert_eq!(got, 1);
    }
}

proptest! {
    /// The receiver's length rule (everything up to and including the '\n'
    /// counts, at most 60) and the payload bound that follows from it.
    #[test]
    fn receiver_takes_exactly_the_lines_that_fit(
        target in device(),
        payload in prop::collection::vec(any::<u8>(), 0..=45),
        bare_newline in any::<bool>(),
        noise in prop::collection::vec(any::<u8>(), 0..200),
    ) {
        type Rx = Receiver<60>;
        let mut rx = Rx::new(AddressFilter::any());
        // Whatever came before, after a '\n' every frame handed out is within
        // the bounds, and a data frame decodes into max_payload_len bytes.
        for &b in noise.iter().chain(b"\n") {
            if let Some(Ok(p)) = rx.push(b) {
                prop_assert!(p.into_inner().len() <= Rx::max_frame_len());
                let mut out = [0u8; Rx::max_payload_len()];
                prop_assert!(p.decode_payload(&mut out).is_ok());
            }
        }
        let repr = DataRepr { target, source: DeviceId::COMPUTER, payload: &payload };
        let mut line = [0u8; 80];
        let mut n = repr.emit(&mut line).unwrap();
        if bare_newline {
            line[n - 2] = b'\n';
            n -= 1;
        }
        let mut got = None;
        for &b in &line[..n] {
            if let Some(r) = rx.push(b) {
                got = Some(r.map(|p| p.into_inner().len()));
            }
        }
        if n <= 60 {
            prop_assert_eq!(got, Some(Ok(n - if bare_newline { 1 } else { 2 })));
            prop_assert!(payload.len() <= protocol::MAX_FRAME_PAYLOAD_LEN);
        } else {
            prop_assert_eq!(got, Some(Err(protocol::Error::Overlong)));
        }
    }
}
