// The code tables of jishou, as data. The roof types, parts, structures and the R-DE components
// follow the seed's coding schema; the component tables of the other structures are the
// project's extension (names of the usual Qing official-style members, Qing gongcheng zuofa).
#include <iterator>

#include "library/codes.hpp"

namespace jishou {
namespace {

// Rigid code: the roof type of the building the component belongs to (highest rank first).
constexpr CodeName kRoofTypes[] = {
    {"DH", "double-eave hip roof", "chongyan wudian", "重檐庑殿"},
    {"DG", "double-eave gable-and-hip roof", "chongyan xieshan", "重檐歇山"},
    {"DP", "double-eave pyramidal roof", "chongyan cuanjian", "重檐攒尖"},
    {"SH", "hip roof", "wudian", "庑殿"},
    {"SA", "gable-and-hip roof", "xieshan", "歇山"},
    {"SP", "pyramidal roof", "cuanjian", "攒尖"},
    {"SO", "overhanging gable roof", "xuanshan", "悬山"},
    {"SG", "gable roof (round ridge)", "juanpeng", "卷棚"},
    {"SF", "flush gable roof", "yingshan", "硬山"},
};

// Flexible code, level 1: the part of the building.
constexpr CodeName kParts[] = {
    {"P", "platform (stylobate)", "taiji", "台基"},
    {"C", "columns and walls", "wushen", "屋身"},
    {"D", "dou-gong (bracket sets)", "dougong", "斗栱"},
    {"R", "roof", "wuding", "屋顶"},
};

// Flexible code, level 2: the structure within a part.
constexpr StructureName kStructures[] = {
    {'P', {"IP", "platform body", "taiming", "台明"}},
    {'P', {"ST", "steps", "taduo", "踏跺"}},
    {'P', {"CU", "curb and edge stones", "jietiaoshi", "阶条石"}},
    {'P', {"CP", "column plinths", "zhudingshi", "柱顶石"}},
    {'C', {"CC", "columns", "zhu", "柱"}},
    {'C', {"GB", "gable walls", "shanqiang", "山墙"}},
    {'C', {"BA", "balustrades", "langan", "栏杆"}},
    {'C', {"SI", "sill walls", "kanqiang", "槛墙"}},
    {'C', {"WA", "eave and partition walls", "yanqiang", "檐墙"}},
    {'C', {"WI", "windows and doors", "menchuang", "门窗"}},
    {'D', {"CS", "column-top bracket set", "zhutou ke", "柱头科"}},
    {'D', {"LI", "intercolumnar bracket set (on the lintel)", "pingshen ke", "平身科"}},
    {'D', {"IS", "corner bracket set", "jiao ke", "角科"}},
    {'R', {"RI", "ridges", "wuji", "屋脊"}},
    {'R', {"BE", "rafters, purlins and eaves", "chuanlin", "椽檩"}},
    {'R', {"TI", "tiles", "wajian", "瓦件"}},
    {'R', {"DE", "decorative components", "jishi", "脊饰"}},
};

// Flexible code, level 3: the component within a structure.
constexpr ComponentName kComponents[] = {
    // P: platform
    {'P', "IP", {"PV", "floor paving", "mandi", "墁地"}},
    {'P', "IP", {"FL", "rammed-earth fill", "hangtu", "夯土"}},
    {'P', "ST", {"TR", "step treads", "taduoshi", "踏跺石"}},
    {'P', "ST", {"SB", "sloping side slabs", "chuidai", "垂带"}},
    {'P', "ST", {"RA", "ribbed ramp", "jiangcuo", "礓磋"}},
    {'P', "CU", {"ES", "edge stone", "jietiaoshi", "阶条石"}},
    {'P', "CU", {"CO", "corner post stone", "jiaozhushi", "角柱石"}},
    {'P', "CU", {"GS", "ground-line stone", "tuchenshi", "土衬石"}},
    {'P', "CP", {"PB", "plinth block", "zhudingshi", "柱顶石"}},
    {'P', "CP", {"DR", "drum-mirror top", "gujing", "鼓镜"}},
    // C: columns and walls
    {'C', "CC", {"EC", "eave column", "yanzhu", "檐柱"}},
    {'C', "CC", {"GC", "golden (inner) column", "jinzhu", "金柱"}},
    {'C', "CC", {"SC", "short post", "guazhu", "瓜柱"}},
    {'C', "GB", {"GW", "gable wall body", "shanqiang", "山墙"}},
    {'C', "GB", {"WH", "wall head", "chitou", "墀头"}},
    {'C', "BA", {"PO", "baluster post", "wangzhu", "望柱"}},
    {'C', "BA", {"PA", "balustrade panel", "lanban", "栏板"}},
    {'C', "BA", {"SP", "chi-dragon head spout", "chishou", "螭首"}},
    {'C', "SI", {"SW", "sill wall body", "kanqiang", "槛墙"}},
    {'C', "SI", {"SB", "sill board", "taban", "榻板"}},
    {'C', "WA", {"EW", "eave wall", "yanqiang", "檐墙"}},
    {'C', "WA", {"PW", "partition wall", "geduanqiang", "隔断墙"}},
    {'C', "WI", {"LD", "lattice door", "geshan", "槅扇"}},
    {'C', "WI", {"SW", "sill window", "kanchuang", "槛窗"}},
    // D: bracket sets (the same members in each kind of set)
    {'D', "CS", {"BB", "bearing block", "zuodou", "坐斗"}},
    {'D', "CS", {"AR", "bracket arm", "gong", "栱"}},
    {'D', "CS", {"CA", "cantilever", "ang", "昂"}},
    {'D', "CS", {"SB", "small block", "sheng", "升"}},
    {'D', "LI", {"BB", "bearing block", "zuodou", "坐斗"}},
    {'D', "LI", {"AR", "bracket arm", "gong", "栱"}},
    {'D', "LI", {"CA", "cantilever", "ang", "昂"}},
    {'D', "LI", {"SB", "small block", "sheng", "升"}},
    {'D', "IS", {"BB", "bearing block", "zuodou", "坐斗"}},
    {'D', "IS", {"AR", "bracket arm", "gong", "栱"}},
    {'D', "IS", {"CA", "diagonal cantilever", "xie ang", "斜昂"}},
    {'D', "IS", {"SB", "small block", "sheng", "升"}},
    // R: roof
    {'R', "RI", {"MR", "main ridge", "zhengji", "正脊"}},
    {'R', "RI", {"HR", "hip (vertical) ridge", "chuiji", "垂脊"}},
    {'R', "RI", {"CR", "corner ridge", "qiangji", "戗脊"}},
    {'R', "RI", {"SR", "surrounding ridge", "weiji", "围脊"}},
    {'R', "RI", {"RR", "rolled ridge", "guolongji", "过垄脊"}},
    {'R', "BE", {"ER", "eave rafter", "yanchuan", "檐椽"}},
    {'R', "BE", {"FR", "flying rafter", "feichuan", "飞椽"}},
    {'R', "BE", {"PU", "purlin", "lin", "檩"}},
    {'R', "BE", {"CB", "corner beam", "jiaoliang", "角梁"}},
    {'R', "BE", {"RB", "roof boarding", "wangban", "望板"}},
    {'R', "TI", {"GT", "round tile end", "goutou", "勾头"}},
    {'R', "TI", {"DS", "drip tile", "dishui", "滴水"}},
    {'R', "TI", {"CT", "cover (barrel) tile", "tongwa", "筒瓦"}},
    {'R', "TI", {"PT", "pan tile", "banwa", "板瓦"}},
    {'R', "TI", {"RT", "ridge tile", "jitong", "脊筒"}},
    {'R', "DE", {"WS", "wen shou (main-ridge-end beast)", "wenshou", "吻兽"}},
    {'R', "DE", {"ZS", "zou shou (ridge-row beast)", "zoushou", "走兽"}},
    {'R', "DE", {"CS", "chui shou (hip-ridge beast)", "chuishou", "垂兽"}},
    {'R', "DE", {"TS", "tao shou (corner-beam cap beast)", "taoshou", "套兽"}},
    {'R', "DE", {"DO", "other decorative component", "qita", "其他"}},
};

}  // namespace

std::span<const CodeName> roof_type_table() { return {kRoofTypes, std::size(kRoofTypes)}; }
std::span<const CodeName> part_table() { return {kParts, std::size(kParts)}; }
std::span<const StructureName> structure_table() { return {kStructures, std::size(kStructures)}; }
std::span<const ComponentName> component_table() { return {kComponents, std::size(kComponents)}; }

}  // namespace jishou
