//! Parameter sets as SSP 1.0 System Structure Parameter Values files (`.ssv`): one
//! `ssv:ParameterSet` per named set, every parameter of the variable table with its FMI name,
//! type and unit, and the units' SI base-unit exponents, so an SSP tool can apply a set to the FMU
//! without knowing this project.

use qcar::model::Params;
use qcar::model_description::{escape, typed_value};
use qcar::variables::{parameters, VarType, UNITS};

const SSV_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureParameterValues";
const SSC_NAMESPACE: &str = "http://ssp-standard.org/SSP1/SystemStructureCommon";

/// The SSV document of the parameter set `name` with values `params`.
pub fn parameter_set(name: &str, params: &Params) -> String {
    let mut out = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    out += &format!(
        "<ssv:ParameterSet xmlns:ssv=\"{SSV_NAMESPACE}\" xmlns:ssc=\"{SSC_NAMESPACE}\" version=\"1.0\" \
         name=\"{}\" generationTool=\"fmu-build {}\">\n",
        escape(name),
        env!("CARGO_PKG_VERSION")
    );
    out += "  <ssv:Parameters>\n";
    let mut used_units = Vec::new();
    for (v, p) in parameters() {
        let value = typed_value(v.ty, p.get(params));
        let element = match v.ty {
            VarType::Real => match v.unit {
                Some(unit) => {
                    if !used_units.contains(&unit) {
                        used_units.push(unit);
                    }
                    format!("<ssv:Real value=\"{value}\" unit=\"{}\"/>", escape(unit))
                }
                None => format!("<ssv:Real value=\"{value}\"/>"),
            },
            VarType::Integer => format!("<ssv:Integer value=\"{value}\"/>"),
            VarType::Boolean => format!("<ssv:Boolean value=\"{value}\"/>"),
        };
        out += &format!(
            "    <ssv:Parameter name=\"{}\" description=\"{}\">{element}</ssv:Parameter>\n",
            escape(v.name),
            escape(v.description)
        );
    }
    out += "  </ssv:Parameters>\n";
    // Units referenced by the values are defined in the file itself, so the file stands alone.
    out += "  <ssv:Units>\n";
    for unit in UNITS.iter().filter(|u| used_units.contains(&u.name)) {
        let exponents: String = [("kg", unit.kg), ("m", unit.m), ("s", unit.s)]
            .iter()
            .filter(|(_, e)| *e != 0)
            .map(|(k, e)| format!(" {k}=\"{e}\""))
            .collect();
        out += &format!(
            "    <ssc:Unit name=\"{}\"><ssc:BaseUnit{exponents}/></ssc:Unit>\n",
            escape(unit.name)
        );
    }
    out += "  </ssv:Units>\n";
    out += "</ssv:ParameterSet>\n";
    out
}
