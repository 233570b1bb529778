use keratoplan::cornea::Eye;
use keratoplan::fem::{inflate, inp::parse_ccx_displacements, Ordering, State};
use keratoplan::mesh::{build, ElementOrder, MeshOptions, Resolution};
use keratoplan::plan::Preset;
fn main() {
    let eye = Eye::default_eye();
    let mesh = build(&eye, &Preset::Rk4.plan(), &MeshOptions::new(Resolution::Preview, ElementOrder::Quadratic)).unwrap();
    let dat = std::fs::read_to_string("/tmp/ccx/intact.dat").unwrap();
    let ccx = parse_ccx_displacements(&dat);
    let s = inflate(&mesh, &eye, State::Intact, Ordering::NestedDissection).unwrap();
    let (mut maxd, mut maxu) = (0.0f64, 0.0f64);
    let mut worst = 0;
    for (v, u) in s.displacements.iter().enumerate() {
        let id = mesh.node_info[v].original + 1;
        if let Some(c) = ccx.get(&id) {
            let d = ((u[0]-c[0]).powi(2) + (u[1]-c[1]).powi(2) + (u[2]-c[2]).powi(2)).sqrt();
            if d > maxd { maxd = d; worst = v; }
            maxu = maxu.max((u[0]*u[0]+u[1]*u[1]+u[2]*u[2]).sqrt());
        }
    }
    println!("nodes compared {} max diff {maxd:e} max u {maxu:e} rel {:.4}% at {:?} ours {:?} ccx {:?}", ccx.len(), 100.0*maxd/maxu, mesh.node_info[worst], s.displacements[worst], ccx.get(&(mesh.node_info[worst].original+1)));
}
