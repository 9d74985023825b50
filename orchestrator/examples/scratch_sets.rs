use orchestrator::control::{Controller, Mpc, MpcParams, SolvePath};
#[path = "../benches/common/cold_inputs.rs"]
mod cold_inputs;
fn main() {
    let preset = std::env::args().nth(1).unwrap();
    let p = MpcParams::preset(&preset).unwrap();
    let mut mpc = Mpc::new(p).unwrap();
    for (k, inp) in cold_inputs::cold_inputs(400).iter().enumerate() {
        mpc.reset();
        let d = mpc.step(inp).unwrap();
        let m = mpc.memory();
        let w = m.warm.unwrap();
        let tag = if d.diagnostics.path == SolvePath::InteriorPoint {
            "IPM "
        } else {
            "cold"
        };
        let sig: String = w
            .sigma
            .iter()
            .map(|s| match s {
                1 => '+',
                -1 => '-',
                _ => '0',
            })
            .collect();
        println!(
            "{tag} {k:3} P {:7.1} soc {:.2} v {:5.1} t {:7.1} | sig {sig} bal {} ineqs {:?} iex {:.2}",
            inp.p_demand_kw, inp.soc_b, inp.v_sc, inp.t, w.balance as u8, w.ineqs, w.y[1]
        );
    }
}
